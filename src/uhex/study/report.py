"""The study report: DIR/report.md, DIR/report.html, DIR/runs.csv and DIR/figures/, from the store alone.

:func:`build_report` computes the report's data once (:func:`uhex.study.reportdata.report_data`:
statistics, best designs, their re-check on finer sweeps), lays it out as a list of blocks
(:mod:`uhex.study.report_layout`: headings, paragraphs, lists, tables, images, with the prose
of ``data/report.toml`` and the paper's numbers of ``data/published.toml``) and renders the
blocks through the Jinja2 templates ``templates/report.md.j2`` and ``templates/report.html.j2``.
``report.html`` is self-contained: the figures are embedded as base64 data URIs.
"""
from __future__ import annotations

import base64
import html
import re
from contextlib import contextmanager
from pathlib import Path

from jinja2 import Environment, PackageLoader, StrictUndefined

from . import figures
from .report_blocks import Block
from .report_layout import layout
from .reportdata import report_data

_MIME = {".png": "image/png", ".gif": "image/gif", ".svg": "image/svg+xml"}


def build_report(store, study: str, out_dir: str | Path, *, with_figures: bool = True,
                 second_process: bool = False) -> dict[str, Path]:
    """Write report.md, report.html, runs.csv and figures/ into ``out_dir``; returns their paths.

    ``with_figures=False`` leaves the figures out (a quick look at the numbers).
    ``second_process``: the best design's animation is made in a second process (started first,
    so that it imports matplotlib while the report's data are computed) while this one draws the
    other figures: the same files, sooner where a second core is free.
    """
    out_dir = Path(out_dir)
    fig_dir = out_dir / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    with _drawing_process(with_figures and second_process) as submit:
        data = report_data(store, study)
        drawn = figures.report_figures(data, fig_dir, submit) if with_figures else {}
    blocks = layout(data, {k: (title, p.relative_to(out_dir).as_posix()) for k, (title, p) in drawn.items()},
                    out_dir, with_figures)
    written: dict[str, Path] = {f"figure:{k}": p for k, (_, p) in drawn.items()}
    md_path = out_dir / "report.md"
    md_path.write_text(render_markdown(blocks), encoding="utf-8")
    written["markdown"] = md_path
    html_path = out_dir / "report.html"
    html_path.write_text(render_html(blocks, out_dir, title=f"U-HEx study {data.record.name}"), encoding="utf-8")
    written["html"] = html_path
    csv_path = out_dir / "runs.csv"
    store.export_csv(csv_path, study)
    written["csv"] = csv_path
    return written


@contextmanager
def _drawing_process(wanted: bool):
    """``submit(fn, *args)`` of a spawned process that has imported the figures (None: not ``wanted``)."""
    if not wanted:
        yield None
        return
    from ..workers import process_pool

    pool = process_pool(1, initializer=_import_figures)
    try:
        yield pool.submit
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _import_figures() -> None:
    """The drawing process's start: the figures' module and matplotlib imported."""
    import importlib

    importlib.import_module(figures.__name__)


# --- rendering ------------------------------------------------------------------------------

def _md_cell(text) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


_CODE = re.compile(r"`([^`]+)`")
_BOLD = re.compile(r"\*\*(.+?)\*\*")
_ITALIC = re.compile(r"(?<![\w*])\*(?![\s*])(.+?)(?<![\s*])\*(?![\w*])")


def inline_html(text) -> str:
    """The Markdown inline marks of the prose (`code`, **bold**, *italic*) as HTML, the rest escaped."""
    parts = _CODE.split(str(text))
    out = []
    for i, part in enumerate(parts):
        if i % 2:
            out.append(f"<code>{html.escape(part, quote=False)}</code>")
            continue
        s = html.escape(part, quote=False)
        s = _BOLD.sub(r"<strong>\1</strong>", s)
        out.append(_ITALIC.sub(r"<em>\1</em>", s))
    return "".join(out)


def _environment() -> Environment:
    env = Environment(loader=PackageLoader("uhex.study", "templates"), autoescape=False, trim_blocks=True,
                      lstrip_blocks=True, keep_trailing_newline=True, undefined=StrictUndefined)
    env.filters["md_cell"] = _md_cell
    env.filters["inline"] = inline_html
    env.filters["attr"] = lambda s: html.escape(str(s), quote=True)
    return env


def render_markdown(blocks: list[Block]) -> str:
    text = _environment().get_template("report.md.j2").render(blocks=blocks)
    return re.sub(r"\n{3,}", "\n\n", text).strip() + "\n"


_CSS = """body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;max-width:1100px;margin:2em auto;
padding:0 1em;line-height:1.45;color:#222}table{border-collapse:collapse;margin:1em 0;font-size:0.9em}
th,td{border:1px solid #ccc;padding:0.25em 0.6em}th{background:#f0f0f0}img{max-width:100%}
blockquote{border-left:4px solid #c33;margin:1em 0;padding:0.2em 1em;background:#fff4f4}
code{background:#f4f4f4;padding:0 0.2em}"""


def _data_uri(path: Path) -> str:
    mime = _MIME.get(path.suffix.lower(), "application/octet-stream")
    return f"data:{mime};base64,{base64.b64encode(path.read_bytes()).decode('ascii')}"


def render_html(blocks: list[Block], base_dir: Path, title: str = "report") -> str:
    """One self-contained HTML page: the same blocks, images inlined as data URIs."""
    images = {b.src: _data_uri((Path(base_dir) / b.src).resolve()) for b in blocks if b.kind == "image"}
    return _environment().get_template("report.html.j2").render(blocks=blocks, images=images, title=title, css=_CSS)


__all__ = ["build_report", "render_markdown", "render_html", "inline_html"]
