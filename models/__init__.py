"""ShockLab simulation engine: quarter-car models of a car on a phase-angle test stand."""

import os

# numba's parallel kernels run on libgomp, whose threads otherwise spin after every batch
# of runs: in a friction fit (serial runs between parallel batches) that spinning was a
# third of the process's CPU time, taken from the service and the other workers beside
# it. Read by libgomp when it loads (the first parallel run), so set on import.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
