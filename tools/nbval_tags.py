"""Move nbval's comment markers (``# NBVAL_CHECK_OUTPUT`` ...) of the chapters into cell tags, which the HTML
reader does not see (nbval reads both: ``nbval-check-output`` ...).  Usage: python tools/nbval_tags.py book/*.ipynb"""
import sys

import nbformat

MARKERS = ("NBVAL_CHECK_OUTPUT", "NBVAL_IGNORE_OUTPUT", "NBVAL_SKIP", "NBVAL_RAISES_EXCEPTION")


def move(path: str) -> int:
    nb = nbformat.read(path, as_version=4)
    moved = 0
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        lines = cell.source.split("\n")
        keep = []
        for line in lines:
            marker = line.strip().lstrip("#").strip()
            if marker in MARKERS:
                tag = marker.lower().replace("_", "-")
                tags = cell.metadata.setdefault("tags", [])
                if tag not in tags:
                    tags.append(tag)
                moved += 1
            else:
                keep.append(line)
        cell.source = "\n".join(keep)
    if moved:
        nbformat.write(nb, path)
    return moved


if __name__ == "__main__":
    for p in sys.argv[1:]:
        print(p, move(p))
