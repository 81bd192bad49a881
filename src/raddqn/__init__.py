"""raddqn: a reproducible replication suite for RadDQN (Sadhu, Sadhu and Anand).

Importing the package registers the Gymnasium environment ``RadGrid-v0`` (and its native
vector environment, ``gymnasium.make_vec("RadGrid-v0", num_envs=B)``). Gymnasium is a
dependency of the package, but the trainer and ``raddqn bench`` need only torch, NumPy,
PyYAML and tqdm, so they also run from a source tree (``PYTHONPATH=src``) on a machine that
lacks Gymnasium, such as a GPU image with no package registry (``benchmarks/cuda_check.sh``).
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("raddqn")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0"

try:
    import gymnasium
except ImportError:  # pragma: no cover - exercised in a subprocess by tests/test_bench.py
    gymnasium = None

if gymnasium is not None and "RadGrid-v0" not in gymnasium.registry:
    gymnasium.register(id="RadGrid-v0", entry_point="raddqn.world.env:RadGridEnv",
                       vector_entry_point="raddqn.world.vector_env:RadGridVectorEnv")
