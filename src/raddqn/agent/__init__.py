"""The agent: RadDQN and how it trains.

Table I (:mod:`.hyper`), the network (:mod:`.qnet`), experience replay and eq. 1
(:mod:`.replay`), Algorithm 1 (:mod:`.exploration`), Algorithm 2 (:mod:`.sync`) and the win
history both read (:mod:`.history`), the trainer (:mod:`.train`, and its compiled step
:mod:`.fused` with ``csrc/``, built by the compiler that :mod:`.compiler` finds), the final
greedy walk (:mod:`.greedy`), training runs to completion with checkpoints (:mod:`.runner`), a
run's name and path (:mod:`.run_id`), each run's files (:mod:`.run_files`) and the machine
that trained it (:mod:`.fingerprint`). It builds on :mod:`raddqn.world` only.
"""
