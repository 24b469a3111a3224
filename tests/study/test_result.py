"""The study's file schema is declared once: the array fields of Study and Validated are exactly its entries."""
import dataclasses

import numpy as np

from lagpair.study.result import STUDY_SCHEMA, VALIDATED_SCHEMA, Study, Validated, _expected_arrays


def test_the_array_fields_are_the_schema():
    study = {f.name for f in dataclasses.fields(Study)} - {"config", "curve_bin", "selection", "test", "timings",
                                                             "provenance"}
    assert study == set(STUDY_SCHEMA) and Study.ARRAYS == tuple(STUDY_SCHEMA)
    validated = {f.name for f in dataclasses.fields(Validated)} - {"flows", "n"}
    assert validated == set(VALIDATED_SCHEMA) and Validated.ARRAYS == tuple(VALIDATED_SCHEMA)


def test_expected_arrays_fill_the_sizes():
    out = _expected_arrays(K=3, B=2, bins=5)
    assert out["policies"] == ((3, 2, 16), np.dtype("int64")) and out["curves"] == ((2, 5, 4), np.dtype("float32"))
    assert out["test_best_cross"] == ((2, 81, 2, 2), np.dtype("float64"))
    assert out["selection_minus_heuristics"] == ((2, 81), np.dtype("float64"))
    assert len(out) == len(STUDY_SCHEMA) + 2 * len(VALIDATED_SCHEMA)
