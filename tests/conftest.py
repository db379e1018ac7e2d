"""Test-suite settings: one torch thread per test process.

The suite runs on 2-core machines beside subprocesses of its own (environment workers, local
experiment pools); several multi-threaded torch processes on two cores spin against each other
and run many times slower. One thread keeps every test fast and changes no result that a test
compares (each comparison is made within one process).
"""

import torch

torch.set_num_threads(1)
