"""pytest configuration: draw figures off-screen (the notebooks keep their inline backend)."""
import matplotlib

matplotlib.use("Agg")
