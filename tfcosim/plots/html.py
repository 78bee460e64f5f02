"""Self-contained HTML pages with Plotly figures: the run report
(:mod:`.report`), the study index (:mod:`.index`) and the ``simulate``
report (:mod:`.simreport`).

A page is one file that opens offline: Plotly's JavaScript (the bundle the
``plotly`` Python package ships, read from its package data without
importing plotly's Python figure machinery) is embedded once, inline; the
figures are plain ``{"data": [...], "layout": {...}}`` dicts built with
numpy here and handed to ``Plotly.newPlot`` from a JSON block. Nothing is
loaded from the network and no server is needed.

Series are decimated for display to the extremes of each pixel column
(:func:`display_indices`: the first and last sample, and the minimum and
maximum of every bucket of about one pixel), so a spike a figure is about
survives, and written with as many decimals as the quantity needs
(:func:`array`).
"""
from __future__ import annotations

import base64
import html as _html
import json
from functools import lru_cache
from pathlib import Path
from typing import Dict, Iterable, Mapping, Optional, Sequence

import numpy as np

__all__ = ["Page", "plotly_js", "array", "typed", "display_indices", "page", "write_page", "esc", "summary_table",
           "BUCKETS", "PLOT_CONFIG", "COLORS"]

#: pixel columns a figure is decimated to (a report's plots are at most about
#: this wide; each bucket keeps its minimum and maximum, so about twice as many points)
BUCKETS = 1600
#: one colour per run (or signal), Plotly's default colour cycle
COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
          "#bcbd22", "#17becf")
#: Plotly's options for every figure: no logo, no link to an online editor,
#: the plots follow the window width
PLOT_CONFIG = {"displaylogo": False, "responsive": True, "scrollZoom": False, "showLink": False,
               "toImageButtonOptions": {"format": "png", "scale": 2}}

_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:0 auto;max-width:1400px;
padding:0 16px 40px;color:#222}
h1{font-size:1.3em;margin:16px 0 4px} h2{font-size:1.1em;margin:22px 0 6px}
.sub{color:#555;font-size:.9em;margin-bottom:10px}
table{border-collapse:collapse;font-size:.85em;margin:6px 0}
td,th{border:1px solid #ccc;padding:2px 7px;text-align:left;vertical-align:top}
th{background:#f2f2f2} th.sort{cursor:pointer} th.sort:after{content:" \\2195";color:#999}
.kv td:first-child{color:#555}
.status-ok{color:#176c2b;font-weight:bold} .status-bad{color:#b00020;font-weight:bold}
.warn{background:#fff4ce;border:1px solid #e0c060;padding:6px 10px;margin:8px 0;font-size:.9em}
.plot{width:100%} .note{color:#555;font-size:.85em}
img.fig{max-width:100%;border:1px solid #ddd;margin:6px 0}
"""


@lru_cache(maxsize=1)
def plotly_js() -> bytes:
    """The minified plotly.js bundle of the installed ``plotly`` package (UTF-8)."""
    import importlib.util
    spec = importlib.util.find_spec("plotly")
    if spec is None or not spec.submodule_search_locations:
        raise RuntimeError("the HTML report needs the plotly package (pip install plotly)")
    path = Path(list(spec.submodule_search_locations)[0]) / "package_data" / "plotly.min.js"
    try:
        js = path.read_bytes()
    except OSError as e:
        raise RuntimeError(f"plotly's JavaScript bundle {path}: {e.strerror}") from None
    return js.replace(b"</script", b"<\\/script")


def array(a, decimals: Optional[int] = None) -> list:
    """``a`` as a JSON-ready list: rounded to ``decimals`` (fewer bytes, the
    digits a plot can show), non-finite values as ``None`` (a gap in a line)."""
    a = np.asarray(a, dtype=float)
    if decimals is not None:
        a = np.round(a, decimals)
    fin = np.isfinite(a)
    if fin.all():
        return a.tolist()
    return np.where(fin, a, None).tolist()


def typed(a) -> Dict[str, str]:
    """A 1-D or 2-D array as Plotly's typed-array JSON (float32, base64):
    about a third of the bytes of the numbers as text and no formatting
    work (for grids, whose values need no more than float32's 7 digits)."""
    a = np.ascontiguousarray(a, dtype="<f4")
    out = {"dtype": "f4", "bdata": base64.b64encode(a.tobytes()).decode("ascii")}
    if a.ndim > 1:
        out["shape"] = ",".join(str(n) for n in a.shape)
    return out


def display_indices(n: int, *series, buckets: int = BUCKETS) -> np.ndarray:
    """Indices into ``n`` samples that keep the first and the last and, in each
    of ``buckets`` equal runs of samples (about one pixel column each), the
    minimum and the maximum of every series (NaNs ignored): every extreme a
    plot of the full series would show is in the decimated one."""
    if n <= 2 * buckets:
        return np.arange(n)
    edges = np.linspace(0, n, buckets + 1).astype(np.int64)
    width = int(np.max(np.diff(edges)))
    # pad every bucket to the widest with NaN, so one reshape covers them all
    starts = edges[:-1]
    idx = starts[:, None] + np.arange(width)[None, :]
    valid = idx < edges[1:, None]
    idx = np.where(valid, idx, starts[:, None])
    keep = [np.array([0, n - 1]), starts]
    for s in series:
        v = np.asarray(s, dtype=float)[idx]
        lo = np.where(valid & ~np.isnan(v), v, np.inf)
        hi = np.where(valid & ~np.isnan(v), v, -np.inf)
        keep.append(idx[np.arange(buckets), np.argmin(lo, axis=1)])
        keep.append(idx[np.arange(buckets), np.argmax(hi, axis=1)])
    return np.unique(np.concatenate(keep))


def esc(text) -> str:
    return _html.escape(str(text), quote=True)


def summary_table(rows: Iterable[Sequence[object]], cls: str = "kv") -> str:
    """A two-or-more-column HTML table of already formatted cells (escaped here)."""
    body = "".join("<tr>" + "".join(f"<td>{esc(c)}</td>" for c in r) + "</tr>" for r in rows)
    return f'<table class="{cls}">{body}</table>'


def _json_block(obj) -> str:
    return json.dumps(obj, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")


#: draws every figure of the page's JSON block
_BOOT_JS = """
(function(){
const F = JSON.parse(document.getElementById('tfcosim-figures').textContent);
const cfg = JSON.parse(document.getElementById('tfcosim-config').textContent);
window.tfcosimFigures = F;
for (const [id, fig] of Object.entries(F)) { Plotly.newPlot(document.getElementById(id), fig.data, fig.layout, cfg); }
})();
"""


class Page(list):
    """A page as its parts (str, and the plotly.js bundle as bytes): written
    one after the other, so the 5 MB page is never copied whole."""

    def text(self) -> str:
        return "".join(p.decode("utf-8") if isinstance(p, bytes) else p for p in self)


def page(title: str, body_html: str, figures: Mapping[str, Mapping], extra_js: str = "") -> Page:
    """A complete HTML page: ``body_html`` (which holds a ``<div id=...>`` for
    every key of ``figures``), Plotly inline, and the figures drawn on load."""
    head = ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>{esc(title)}</title><style>{_CSS}</style>\n")
    parts = Page([head])
    if figures:
        parts += ["<script>", plotly_js(), "</script>\n"]
    parts.append("</head><body>\n" + body_html
                 + f'\n<script type="application/json" id="tfcosim-figures">{_json_block(dict(figures))}</script>'
                 + f'\n<script type="application/json" id="tfcosim-config">{_json_block(PLOT_CONFIG)}</script>'
                 + (f"\n<script>{_BOOT_JS}</script>" if figures else "")
                 + (f"\n<script>{extra_js}</script>" if extra_js else "")
                 # every script has run (a test waits for this)
                 + f"\n<script>document.body.setAttribute('data-rendered', '{len(figures)}');</script>"
                 + "\n</body></html>\n")
    return parts


def write_page(path: Path, parts) -> Path:
    """Write a :class:`Page` (or a string) atomically (a temporary file renamed)."""
    from ..util.files import atomic_write
    path = Path(path)
    parts = [parts] if isinstance(parts, str) else parts

    def write(f):
        for p in parts:
            f.write(p if isinstance(p, bytes) else p.encode("utf-8"))
    atomic_write(path, write, mode="wb")
    return path
