"""``social-affect analyse``: read every PATH, then write the tables, figures, report and
provenance into one folder (staged beside it and swapped in together)."""

from __future__ import annotations

import io
import multiprocessing
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import pandas as pd
from tqdm.auto import tqdm

from experiments import UsageError
from experiments.analyse import design, html
from experiments.analyse.figures import FigureJob, figure_jobs
from experiments.analyse.groups import groups_of, key_columns
from experiments.analyse.report import build_report
from experiments.analyse.results import compute_results
from experiments.analyse.sources import PROVENANCE, Source, default_out, load_source
from experiments.analyse.tables import Tables, compute_tables
from experiments.outputs import check_output_dir, provenance_header, staged_output
from social_affect.metrics import shared_index
from social_affect.traces import atomic_write_bytes, write_json, write_text


def _write_frame(frame: pd.DataFrame, folder: Path, name: str) -> list[str]:
    """One table as ``name.csv`` and ``name.parquet``; the two names."""
    plain = frame.copy()
    plain.attrs = {}  # keep the files a function of the values only
    atomic_write_bytes(folder / f"{name}.csv", lambda tmp: plain.to_csv(tmp, index=False))
    atomic_write_bytes(folder / f"{name}.parquet", lambda tmp: plain.to_parquet(tmp, index=False))
    return [f"{name}.csv", f"{name}.parquet"]


def _write_tables(tables: Tables, folder: Path) -> list[str]:
    """Every metric table, and the not-applicable list, as CSV and Parquet; the names."""
    files: list[str] = []
    for name, frame in tables.frames.items():
        files += _write_frame(frame, folder, name)
    if tables.not_applicable:
        files += _write_frame(
            pd.DataFrame(tables.not_applicable, columns=["metric", "where", "reason"]),
            folder,
            "not_applicable",
        )
    return files


_JOBS: list = []  # the figure jobs a forked drawing process inherits (set just before forking)


def _draw_one(
    job: FigureJob, folder: Path, formats: Sequence[str], dpi: int
) -> tuple[list[str], bytes]:
    """Draw one figure into ``folder`` in each format: the names written and the bytes the
    report embeds (PNG, else SVG, else a PNG made in memory only)."""
    from social_affect.plotting import save_figure

    path = folder / job.file
    if path.suffix == ".gif":
        job.draw(path)
        return [job.file], path.read_bytes()
    fig = job.draw(None)
    written = save_figure(fig, path, formats, dpi)
    embedded = [w for w in written if w.suffix in (".png", ".svg")]
    if embedded:
        return [w.name for w in written], embedded[0].read_bytes()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    return [w.name for w in written], buffer.getvalue()


def _draw_inherited(task: tuple[int, Path, Sequence[str], int]) -> tuple[list[str], bytes]:
    index, folder, formats, dpi = task
    return _draw_one(_JOBS[index], folder, formats, dpi)


MIN_FORKED_FIGURES = 6
"""Fewer figures than this are drawn in this process: forking costs more than it saves
(the default analysis of a sweep draws 3, and was no faster forked)."""


def _processes(jobs: Sequence[FigureJob]) -> int:
    """Drawing processes: one per core up to 2, for at least :data:`MIN_FORKED_FIGURES`
    figures, where processes can be forked (so the jobs, closures over the tables, are
    inherited rather than pickled); 1 otherwise."""
    if len(jobs) < MIN_FORKED_FIGURES or "fork" not in multiprocessing.get_all_start_methods():
        return 1
    return max(1, min(2, len(jobs), len(os.sched_getaffinity(0))))


def _draw(
    jobs: Sequence[FigureJob],
    folder: Path,
    progress: bool | None,
    formats: Sequence[str] = ("png",),
    dpi: int = 100,
    meanwhile: Callable[[], Any] = lambda: None,
) -> tuple[list[tuple[FigureJob, bytes]], list[str]]:
    """Draw every figure into ``folder`` in each format; each job with the bytes the report
    embeds, and the names written, in the order of ``jobs``. ``meanwhile()`` is called in
    this process while the figures are drawn (writing the tables).

    The figures are drawn in two forked processes where there are two cores: each figure
    is drawn by the same code from the same (inherited) state as in one process, so the
    files are the same bytes; only the order of the work differs.
    """
    import social_affect.plotting  # noqa: F401  (imported once, before forking)

    show = sys.stderr.isatty() if progress is None else progress
    count = _processes(jobs)
    tasks = [(i, folder, tuple(formats), dpi) for i in range(len(jobs))]
    bar = dict(total=len(jobs), desc="figures", unit="fig", disable=not show)
    if count == 1:
        meanwhile()
        _JOBS[:] = jobs
        try:
            results = [_draw_inherited(t) for t in tqdm(tasks, **bar)]
        finally:
            _JOBS.clear()
    else:
        _JOBS[:] = jobs
        try:
            with multiprocessing.get_context("fork").Pool(count) as pool:
                pending = pool.imap(_draw_inherited, tasks)
                meanwhile()
                results = list(tqdm(pending, **bar))
        finally:
            _JOBS.clear()
    drawn = [(job, data) for job, (_, data) in zip(jobs, results, strict=True)]
    return drawn, [name for names, _ in results for name in names]


def analyse(
    sources: Sequence[Source | str | os.PathLike],
    folder: Path,
    progress: bool | None = None,
    *,
    reference: str | None = None,
    per_cell: bool = False,
    formats: Sequence[str] = ("png",),
    dpi: int = 100,
) -> dict[str, Any]:
    """Analyse the sources (or paths) and write every output but provenance into ``folder``.

    Parameters
    ----------
    reference : str, optional
        The condition every other is compared with (default: ``baseline`` if a condition
        has that name, else the first condition); a name no run has is a UsageError.
    per_cell : bool
        Also draw every group's own figures (a sweep's cells, several sources) and the GIFs.
    formats, dpi
        The figure files: any of png, svg, pdf, at ``dpi``.

    Returns
    -------
    dict
        ``files`` (names written), ``sources``, ``groups``, ``not_applicable``, ``reference``.
    """
    sources = [s if isinstance(s, Source) else load_source(s) for s in sources]
    folder = Path(folder)
    groups = groups_of(sources)
    chosen = design.choose_reference(groups, reference)  # before any work
    keys = key_columns(groups)
    fields = design.swept_fields(sources)
    with shared_index():  # every metric on one table shares its index (the tables are not changed)
        tables = compute_tables(groups)
        found = compute_results(
            tables, groups, keys, chosen, fields, design.reference_values(sources, fields)
        )
    files: list[str] = []

    def write_tables() -> None:
        files.extend(_write_tables(tables, folder))
        for name, frame in found.frames.items():
            files.extend(_write_frame(frame, folder, name))

    jobs = figure_jobs(groups, tables, found, per_cell=per_cell)
    drawn, names = _draw(jobs, folder, progress, formats, dpi, meanwhile=write_tables)
    files += names
    files.append("report.html")
    changes = design.condition_changes(sources, chosen)
    report = build_report(sources, groups, tables, drawn, sorted(files), found, chosen, changes)
    write_text(html.render(report), folder / "report.html")
    return {
        "files": files,
        "sources": sources,
        "groups": groups,
        "not_applicable": tables.not_applicable,
        "reference": chosen,
    }


def provenance(sources: Sequence[Source], files: Sequence[str]) -> dict[str, Any]:
    """``provenance.json``: the shared header, then every source's path, kind and origin."""
    return {
        **provenance_header("analyse"),
        "sources": [
            {
                "name": s.name,
                "path": str(s.path.resolve()),
                "kind": s.kind,
                "runs": int(s.traces["run_id"].nunique()),
                "rows": len(s.traces),
                "made_by": None if s.provenance is None else s.provenance.get("command"),
                "source_git": None if s.provenance is None else s.provenance.get("git"),
            }
            for s in sources
        ],
        "files": sorted(files),
    }


def _options(args) -> dict[str, Any]:
    """``--reference``, ``--per-cell``, ``--format`` and ``--dpi``, checked (absent: defaults)."""
    from social_affect.plotting.canvas import check_dpi, parse_formats

    try:
        formats = parse_formats(getattr(args, "format", None) or "png")
        dpi = check_dpi(getattr(args, "dpi", None) or 100)
    except ValueError as error:
        raise UsageError(f"--format/--dpi: {error}") from None
    return {
        "reference": getattr(args, "reference", None),
        "per_cell": bool(getattr(args, "per_cell", False)),
        "formats": formats,
        "dpi": dpi,
    }


def command(args) -> int:
    """``social-affect analyse``: read every PATH, check the folder, then analyse."""
    paths = list(args.paths)
    options = _options(args)
    out = Path(args.out) if args.out is not None else default_out(paths)
    from experiments.analyse import external  # tables from outside the simulator

    sources = [
        external.source(p, args) if external.wanted(p, args) else load_source(p) for p in paths
    ]
    design.choose_reference(groups_of(sources), options["reference"])
    check_output_dir(out, force=args.force, command="analyse")
    inputs = {s.path.resolve() for s in sources}
    if out.resolve() in inputs:
        raise UsageError(f"--out: {out} is one of the PATHs being analysed")
    with staged_output(out, force=args.force, command="analyse") as stage:
        result = analyse(sources, stage, **options)
        write_json(provenance(sources, result["files"]), stage / PROVENANCE)
    print(f"analysed {len(result['groups'])} group(s) into {out}:")
    print(f"  {len(result['files'])} files; reference condition {result['reference']!r}")
    print(f"  open {out / 'report.html'}")
    if result["not_applicable"]:
        print(f"  {len(result['not_applicable'])} metric(s) do not apply (listed in the report)")
    return 0
