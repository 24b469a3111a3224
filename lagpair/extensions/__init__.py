"""Extensions of the paper's model beyond what the paper computes, built on the core layers (model, control, chaos).

:mod:`lagpair.extensions.rough` holds the rough flow: a synthetic Kolmogorov flow of many shells, the pair in its
inertial range and the scaling laws measured on it (the paper's Conclusions name this step).
"""
