"""Canonical interaction and segment names (thesis Section 4.1, Table 4.1), aliases, structure.

Every loader uses the publisher's interaction order (0 wave, 1 handshake,
2 rocket, 3 parachute) so that label indices agree across datasets. Names
other sources use for the same interactions are listed once, in
``INTERACTION_ALIASES``, and applied at load (``canonical_interaction``);
``data.label_map`` renames anything else. An interaction the structure rule
does not know gets the generic structure: the shared initiation
(``GENERIC_INITIATION``), one non-cyclic main segment named after the
interaction, the shared return.
"""

from __future__ import annotations

import re

__all__ = [
    "INTERACTION_NAMES",
    "INTERACTION_ALIASES",
    "SEGMENT_NAMES",
    "SEGMENT_CYCLIC",
    "INITIATION_SEGMENT",
    "MAIN_SEGMENT",
    "RETURN_SEGMENT",
    "GENERIC_INITIATION",
    "canonical_interaction",
    "interaction_structure",
    "segment_vocabulary",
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
GENERIC_INITIATION = "reach"

# Other spellings of the four interactions (after lower-casing, '-'/' ' -> '_').
INTERACTION_ALIASES: dict[str, str] = {
    "wave": "wave", "waving": "wave", "hand_wave": "wave", "handwave": "wave", "hand_waving": "wave",
    "handshake": "handshake", "hand_shake": "handshake", "shake": "handshake", "shaking": "handshake",
    "hand_shaking": "handshake",
    "rocket": "rocket", "rocket_fistbump": "rocket", "rocket_fist_bump": "rocket",
    "parachute": "parachute", "parachute_fistbump": "parachute", "parachute_fist_bump": "parachute",
}


def _normalise(name: str) -> str:
    return re.sub(r"[\s\-]+", "_", str(name).strip().lower())


def canonical_interaction(name: str) -> str:
    """The canonical name of an interaction: an alias -> its canonical name, anything else unchanged.

    ``"Waving"`` -> ``"wave"``, ``"hand-shake"`` -> ``"handshake"``, ``"hug"`` -> ``"hug"``.
    """
    return INTERACTION_ALIASES.get(_normalise(name), str(name))


def interaction_structure(interaction: str) -> tuple[str, str, str]:
    """``(initiation, main, return)`` segment names of an interaction (generic for unknown names)."""
    name = canonical_interaction(interaction)
    if name in MAIN_SEGMENT:
        return INITIATION_SEGMENT[name], MAIN_SEGMENT[name], RETURN_SEGMENT
    return GENERIC_INITIATION, name, RETURN_SEGMENT


def segment_vocabulary(interaction_names) -> tuple[tuple[str, ...], tuple[bool, ...]]:
    """Segment classes and cyclic flags for a set of interactions: the canonical 7, then one
    non-cyclic main class per interaction the structure rule does not know (in the given order)."""
    names, cyclic = list(SEGMENT_NAMES), list(SEGMENT_CYCLIC)
    for interaction in interaction_names:
        main = interaction_structure(interaction)[1]
        if main not in names:
            names.append(main)
            cyclic.append(False)
    return tuple(names), tuple(cyclic)
