"""Trajectory optimisation (installed as ``jumpctl.ocp``): CasADi programmes on the URDF's model.

The symbolic RNEA/CRBA read from the Pinocchio model (:mod:`.symbolic`), exact derivatives
assembled per function (:mod:`.structured`), the transcriptions (:mod:`.transcription`), the
optimal squat jump co-optimising trajectories, activation instant and stiffness
(:mod:`.problem`, multistart in :mod:`.solve`), the optimal landing (:mod:`.landing`), the
replay of an optimum in the simulator (:mod:`.replay`) and its summary (:mod:`.report`).
"""

__all__: list[str] = []
