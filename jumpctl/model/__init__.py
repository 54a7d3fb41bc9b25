"""The model: one URDF per robot and everything derived from it.

Contact models (flat foot, toe pivot, flight) from one URDF (:mod:`.leg`), the robot's
description (:mod:`.description`), the human model and its anthropometry (:mod:`.human`,
:mod:`.anthropometry`), rigid-body terms (:mod:`.dynamics`), the only impact maps
(:mod:`.impact`), the biarticular link and its activation (:mod:`.link`), start postures
(:mod:`.posture`) and actuators (:mod:`.actuators`).
"""

from jumpctl.model.leg import ACTUATED_JOINTS, REQUIRED_FRAMES, Contact, LegModel

__all__ = ["Contact", "LegModel", "ACTUATED_JOINTS", "REQUIRED_FRAMES"]
