"""The declared result layouts as the tables of ``docs/hdf5-layout.md``.

``python -m kneesim.output.layout_docs`` prints them; ``tests/test_api.py`` checks that the
document holds every one, so the document cannot drift from what the writers write.
"""

from __future__ import annotations

from kneesim.output.layout import Field, layout_table, renamed


def documented_layouts() -> dict[str, tuple[Field, ...]]:
    """Every declared layout by the heading ``docs/hdf5-layout.md`` gives it."""
    from kneesim.output.drawer_results import DRAWER_LAYOUT
    from kneesim.output.extension_results import extension_layout
    from kneesim.output.quasistatic_results import LAXITY_LAYOUT, PASSIVE_FLEXION_LAYOUT
    from kneesim.output.results import (
        CASE_SUMMARY_LAYOUT,
        EQUILIBRIUM_LAYOUT,
        FREQUENCY_RESPONSE_LAYOUT,
        case_history_layout,
    )
    from kneesim.output.sweep_results import HISTORY_LAYOUT

    return {
        "/equilibrium": EQUILIBRIUM_LAYOUT,
        "/cases/case_NNN (always)": CASE_SUMMARY_LAYOUT,
        "/cases/case_NNN (histories)": case_history_layout(("femur", "tibia")),
        "/frequency_response": FREQUENCY_RESPONSE_LAYOUT,
        "/knee_extension": extension_layout(("femur", "tibia", "patella")),
        "/drawer": DRAWER_LAYOUT,
        "/passive_flexion": PASSIVE_FLEXION_LAYOUT,
        "/laxity": renamed(LAXITY_LAYOUT, "step", "force"),
        "sweep case history file": HISTORY_LAYOUT,
    }


if __name__ == "__main__":  # python -m kneesim.output.layout_docs: the tables of the docs
    for heading, fields in documented_layouts().items():
        print(f"### `{heading}`\n\n{layout_table(fields)}\n")
