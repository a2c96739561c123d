"""Shared test settings: one torch thread (the test machine has 2 cores shared by many jobs)."""

import torch as th

th.set_num_threads(1)
