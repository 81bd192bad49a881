"""The command line, ``raddqn`` (:func:`main`): the top layer, over every other.

:mod:`.main` parses the arguments and holds the floor and training commands, :mod:`.study`
the study's commands, :mod:`.speed` ``raddqn bench`` and :mod:`.common` what they share.
"""

from .main import main

__all__ = ["main"]
