"""The study: what the paper's experiment is made of and what it concludes.

The study's defaults (:mod:`.defaults`), statistics over seeds (:mod:`.stats`) and the path
metric (:mod:`.metrics`, eq. 3), the runs' summary (:mod:`.summary`), Table II
(:mod:`.tables`), the paper comparison and its verdicts (:mod:`.compare`), the figures
(:mod:`.figures`, :mod:`.figure_data`), the CI check and its power (:mod:`.check`,
:mod:`.power`), the published bundle (:mod:`.bundle`), the fidelity table (:mod:`.fidelity`)
and Algorithm 2 replayed over the release's logs (:mod:`.release_log`). It builds on
:mod:`raddqn.agent` and :mod:`raddqn.world`.
"""
