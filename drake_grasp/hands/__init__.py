"""Hands as data: a URDF plus one YAML file (``docs/hands.md``).

:mod:`drake_grasp.hands.description` loads and validates the description (plain data, no
plant); the planning scene and the simulation build on it for any hand.
"""

from drake_grasp.hands.description import (DEFAULT_HAND, FORMAT, ClosingSpec, CouplingSpec,
                                           HandDescription, PalmSpec, PreshapeSpec,
                                           load_hand_description, shipped_hands)

__all__ = ["DEFAULT_HAND", "FORMAT", "ClosingSpec", "CouplingSpec", "HandDescription", "PalmSpec",
           "PreshapeSpec", "load_hand_description", "shipped_hands"]
