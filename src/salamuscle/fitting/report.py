"""The thesis' appendix of fits: each run's best parameters swum again at the default step,
reported as a swim with the run's history, and an index page over the runs."""

from __future__ import annotations

from pathlib import Path

from salamuscle.base.errors import InputError
from salamuscle.fitting.run import FitConfig
from salamuscle.io.output_folder import check_replaceable
from salamuscle.report.fit_page import fit_section, index_row, write_index
from salamuscle.swim import RESULT_MARKER, run_swim


def write_run_reports(
    store,
    names: list[str],
    out: Path,
    overwrite: bool = False,
    animation: bool = True,
    progress=lambda text: None,
) -> Path:
    """Write ``out/<name>/`` (the swim results and report of each run's best parameters,
    re-simulated at the default step, with the run's history; its animation unless
    ``animation`` is off) for every name, and ``out/index.html`` over them. Returns the
    index path. A run's folder holding an earlier report is only replaced with
    ``overwrite``; every name and folder is checked first."""
    out = Path(out)
    records = [store.run(name) for name in names]  # unknown names fail before any work
    for record in records:
        if record.best_unit is None:
            raise InputError(f"run {record.name!r} has no finished iteration to report.")
        check_replaceable(out / record.name, RESULT_MARKER, overwrite, "a report")
    rows = []
    for record in records:
        progress(f"{record.name}: simulating the best parameters")
        config = FitConfig.from_dict(record.config)
        built = config.build()
        space = built[0]
        setup = config.swim_setup(
            record.best_unit,
            animation=animation,
            params_source=f"the best of run {record.name}",
            built=built,
        )
        history = store.history(record.name)

        def sections(folder, swum, record=record, history=history, space=space):
            # The default step's error on the page is the swim's own (metrics.json's).
            return [fit_section(record, history, space.names, folder / "figures", swum.error)]

        result = run_swim(setup, out / record.name, overwrite=True, extra_sections=sections)
        rows.append(index_row(record, result.result.metrics()))
    return write_index(rows, out / "index.html")
