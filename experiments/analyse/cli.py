"""``social-affect analyse``: read every PATH, then write the tables, figures, report and
provenance into one folder (staged beside it and swapped in together)."""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pandas as pd
from tqdm.auto import tqdm

from experiments import UsageError
from experiments.analyse import html
from experiments.analyse.figures import FigureJob, figure_jobs
from experiments.analyse.groups import groups_of
from experiments.analyse.report import build_report
from experiments.analyse.sources import PROVENANCE, Source, default_out, load_source
from experiments.analyse.tables import Tables, compute_tables
from experiments.outputs import check_output_dir, provenance_header, staged_output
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


def _draw(
    jobs: Sequence[FigureJob], folder: Path, progress: bool | None
) -> list[tuple[FigureJob, bytes]]:
    """Draw every figure into ``folder``; each job with its file's bytes (for embedding)."""
    drawn = []
    show = sys.stderr.isatty() if progress is None else progress
    for job in tqdm(jobs, desc="figures", unit="fig", disable=not show):
        path = folder / job.file
        job.draw(path)
        drawn.append((job, path.read_bytes()))
    return drawn


def analyse(
    sources: Sequence[Source | str | os.PathLike], folder: Path, progress: bool | None = None
) -> dict[str, Any]:
    """Analyse the sources (or paths) and write every output but provenance into ``folder``.

    Returns
    -------
    dict
        ``files`` (names written), ``sources``, ``groups``, ``not_applicable``.
    """
    sources = [s if isinstance(s, Source) else load_source(s) for s in sources]
    folder = Path(folder)
    groups = groups_of(sources)
    tables = compute_tables(groups)
    files = _write_tables(tables, folder)
    drawn = _draw(figure_jobs(groups, tables), folder, progress)
    files += [job.file for job, _ in drawn]
    files.append("report.html")
    report = build_report(sources, groups, tables, drawn, sorted(files))
    write_text(html.render(report), folder / "report.html")
    return {
        "files": files,
        "sources": sources,
        "groups": groups,
        "not_applicable": tables.not_applicable,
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


def command(args) -> int:
    """``social-affect analyse``: read every PATH, check the folder, then analyse."""
    paths = list(args.paths)
    out = Path(args.out) if args.out is not None else default_out(paths)
    sources = [load_source(p) for p in paths]  # every input is read and checked first
    check_output_dir(out, force=args.force, command="analyse")
    inputs = {s.path.resolve() for s in sources}
    if out.resolve() in inputs:
        raise UsageError(f"--out: {out} is one of the PATHs being analysed")
    with staged_output(out, force=args.force, command="analyse") as stage:
        result = analyse(sources, stage)
        write_json(provenance(sources, result["files"]), stage / PROVENANCE)
    print(f"analysed {len(result['groups'])} group(s) into {out}:")
    print(f"  {len(result['files'])} files; open {out / 'report.html'}")
    if result["not_applicable"]:
        print(f"  {len(result['not_applicable'])} metric(s) do not apply (listed in the report)")
    return 0
