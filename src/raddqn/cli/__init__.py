"""The command line, ``raddqn`` (:func:`main`): the top layer, over every other.

:mod:`.parser` holds every command's flags and help and names the module that implements each
command (:data:`.parser.COMMANDS`); :mod:`.main` parses the arguments and imports that module
only then, so that a command loads only what it uses. The implementations: :mod:`.cases`
(``cases``, ``show``), :mod:`.ground_truth`, :mod:`.train` (``train``, ``train-batch``,
``replay-sync``), :mod:`.study` (the study's tables and figures), :mod:`.runs` (the study's
commands that read trained runs), :mod:`.check` (the CI check), :mod:`.fidelity`,
:mod:`.speed` (``bench``), :mod:`.floors`, :mod:`.floor_show` and :mod:`.floor_truths`
(``floors``), :mod:`.scaling`; :mod:`.common` and :mod:`.reading` are what they share.
"""

from .main import main

__all__ = ["main"]
