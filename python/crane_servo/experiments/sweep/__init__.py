"""Monte Carlo sweeps of the closed loop (issue 11): a spec (:mod:`.spec`), its samples and
scenarios (:mod:`.sampling`), chunks on Dask or in-process with resume (:mod:`.runner`), and
the products: Parquet, summary, figures, worst-case traces (:mod:`.report`).
docs/guides/sweeps.md is the user guide."""

from .runner import run_sweep
from .spec import SweepSpec, load_spec

__all__ = ["SweepSpec", "load_spec", "run_sweep"]
