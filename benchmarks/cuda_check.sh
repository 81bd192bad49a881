#!/usr/bin/env bash
# The GPU rows of issue 3 in one device call (see docs/benchmark.md, "On a GPU"): from the repository
# root of a machine with a CUDA build of torch, NumPy, PyYAML and tqdm (the device image has
# them; the package need not be installed), with the `run` tool:
#     command: bash benchmarks/cuda_check.sh     timeout_s: 590
# Logs go to $OUT (the tool's folder that comes back), else results/cuda_check/.
# Budget: the checks about 1-2 min, then (c) and (b), each under its own time limit so that
# a slow row cannot take the other's time; a row cut off by its limit prints the groups done.
set -uo pipefail
export PYTHONPATH=src PYTHONUNBUFFERED=1
out=${OUT:-results/cuda_check}
mkdir -p "$out"
{ nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv; nproc; python3 -V; } \
    2>&1 | tee "$out/machine.txt"
python3 benchmarks/cuda_check.py --device "${DEVICE:-cuda}" 2>&1 | tee "$out/check.log"
checks=$?  # the timings are worth having even when a check fails: report it at the end
# (c): its two groups (2 and 3 sources, 60 and 180 runs) share the GPU in two processes
timeout "${LIMIT_C:-300}" python3 -m raddqn.cli bench --device "${DEVICE:-cuda}" --which c \
    --jobs "${JOBS_C:-2}" 2>&1 | tee "$out/bench_c.log"
timeout "${LIMIT_B:-150}" python3 -m raddqn.cli bench --device "${DEVICE:-cuda}" --which b \
    2>&1 | tee "$out/bench_b.log"
echo "cuda_check.py exit status: $checks"
exit $checks
