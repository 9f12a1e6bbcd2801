"""The declared result layouts as the tables of ``docs/hdf5-layout.md``.

``python -m kneesim.output.layout_docs`` prints them: the dataset layouts of single runs
(:class:`~kneesim.output.layout.Field` rows) and the run tables of the sweep files
(:class:`~kneesim.output.sweep_tables.RunColumn` rows, as their writers create them).
``tests/test_api.py`` and ``tests/test_sweep_engine.py`` check that the document holds
every one and that the writers write exactly the declared columns, so the document
cannot drift from what the writers write.
"""

from __future__ import annotations

from kneesim.output.layout import Field, layout_table, renamed
from kneesim.output.sweep_tables import RunColumn, columns_table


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


def documented_run_tables() -> dict[str, tuple[RunColumn, ...]]:
    """The run table of every sweep file, in the order its writer creates the columns, by
    the heading ``docs/hdf5-layout.md`` gives it (without the columns of swept
    parameters, which depend on the sweep)."""
    from kneesim.output.case_sweep_results import CASE_COLUMNS
    from kneesim.output.extension_sweep_results import EXTENSION_SWEEP_LAYOUT
    from kneesim.output.quasistatic_sweep_results import (
        LAXITY_SWEEP_LAYOUT,
        PASSIVE_FLEXION_SWEEP_LAYOUT,
    )
    from kneesim.output.sweep_results import GRID_COLUMNS, RUN_COLUMNS
    from kneesim.output.sweep_tables import REUSED_COLUMN

    tables = {"/runs (nervous-leg sweep)": (*GRID_COLUMNS, *RUN_COLUMNS, REUSED_COLUMN)}
    for layout in (EXTENSION_SWEEP_LAYOUT, PASSIVE_FLEXION_SWEEP_LAYOUT, LAXITY_SWEEP_LAYOUT):
        tables[f"/{layout.group}/runs"] = (*CASE_COLUMNS, *layout.all_columns(),
                                           REUSED_COLUMN)  # fmt: skip
    return tables


if __name__ == "__main__":  # python -m kneesim.output.layout_docs: the tables of the docs
    for heading, fields in documented_layouts().items():
        print(f"### `{heading}`\n\n{layout_table(fields)}\n")
    for heading, columns in documented_run_tables().items():
        print(f"### `{heading}`\n\n{columns_table(columns)}\n")
