"""Atlas tests: numerical libraries single-threaded (as in the atlas's worker processes; the
batched far field's small matrix products only lose to thread start-up on a loaded machine)."""

import os

for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")
