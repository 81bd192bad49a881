"""Every test runs torch on one intra-op thread, the trainer's default (`--threads 1`): a run's
numbers are bit-reproducible for a given thread count, and the tests compare runs with each
other (tests that need more threads set them and restore this)."""

import torch

torch.set_num_threads(1)
