"""The world: the floors an agent walks and the yardsticks of a walk.

The paper's scenarios (:mod:`.cases`), the radiation-aware reward (:mod:`.reward`, eq. 2), the
batched floor (:mod:`.core`), the Gymnasium environment ``RadGrid-v0`` (:mod:`.env`) and the
ground truth of a floor (:mod:`.ground_truth`, section II-C and the certified optimum). The
lowest layer above the package's data files: it knows no agent, study or command.
"""
