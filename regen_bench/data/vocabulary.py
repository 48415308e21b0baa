"""Canonical interaction and segment names (thesis Section 4.1, Table 4.1).

Every loader uses the publisher's interaction order (0 wave, 1 handshake,
2 rocket, 3 parachute) so that label indices agree across datasets.
"""

from __future__ import annotations

__all__ = [
    "INTERACTION_NAMES",
    "SEGMENT_NAMES",
    "SEGMENT_CYCLIC",
    "INITIATION_SEGMENT",
    "MAIN_SEGMENT",
    "RETURN_SEGMENT",
]

INTERACTION_NAMES: tuple[str, ...] = ("wave", "handshake", "rocket", "parachute")

SEGMENT_NAMES: tuple[str, ...] = ("raise", "reach", "wave", "shake", "parachute", "rocket", "return")
SEGMENT_CYCLIC: tuple[bool, ...] = (False, False, True, True, True, False, False)

# Interaction structure: initiate -> n x main movement -> return (Figure 4.1).
INITIATION_SEGMENT: dict[str, str] = {
    "wave": "raise", "handshake": "reach", "rocket": "reach", "parachute": "reach",
}
MAIN_SEGMENT: dict[str, str] = {
    "wave": "wave", "handshake": "shake", "rocket": "rocket", "parachute": "parachute",
}
RETURN_SEGMENT = "return"
