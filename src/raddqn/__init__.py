"""raddqn: a reproducible replication suite for RadDQN (Sadhu, Sadhu and Anand).

Importing the package registers the Gymnasium environment ``RadGrid-v0``.
"""

from importlib.metadata import PackageNotFoundError, version

import gymnasium

try:
    __version__ = version("raddqn")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0"

if "RadGrid-v0" not in gymnasium.registry:
    gymnasium.register(id="RadGrid-v0", entry_point="raddqn.env:RadGridEnv")
