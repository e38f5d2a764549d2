"""One look for every HTML report: the stylesheet, the verdict banner that opens each page, tables that fit.

Every report writer builds its page as ``head(title) + banner(...) + sections + FOOT`` and passes
the whole through :func:`finish`, which makes every table fit a 1280 px page (each in a container
that scrolls sideways when it is wider), turns snake_case column headers into words with their
units and prints booleans as yes / no.
"""

from __future__ import annotations

import html
import re

#: The stylesheet of every report (inline, so that a report folder is self-contained).
STYLESHEET = """
body{font-family:system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;margin:0 auto;max-width:1180px;
padding:0 18px 40px;color:#222;line-height:1.4;overflow-wrap:break-word}
h1{font-size:1.45em;margin:0 0 4px}h2{font-size:1.2em;border-bottom:1px solid #ccc;padding-bottom:3px;margin-top:28px}
h3{font-size:1.0em;margin:16px 0 6px}
.verdict-banner{border:2px solid #757575;background:#f2f2f2;border-radius:6px;padding:12px 16px;margin:16px 0 12px}
.verdict-banner.good{border-color:#2e7d32;background:#eef7ee}.verdict-banner.bad{border-color:#c62828;background:#fdecea}
.verdict-banner.mixed{border-color:#ef6c00;background:#fff3e0}
.verdict-banner .headline{font-size:1.1em;font-weight:bold;margin:4px 0}.verdict-banner .detail{margin:2px 0 0}
.badge{display:inline-block;padding:2px 10px;border-radius:4px;font-weight:bold;color:#fff;font-size:.9em;
vertical-align:middle;margin-right:6px}
.badge.ok,.badge.feasible,.badge.good{background:#2e7d32}
.badge.failed,.badge.implausible,.badge.infeasible,.badge.bad{background:#c62828}
.badge.not-assessed,.badge.not-rated,.badge.unchecked,.badge.neutral{background:#757575}.badge.mixed{background:#ef6c00}
p.fail{color:#a00}p.unchecked{color:#555}
.verdict{border:2px solid #999;padding:8px 12px;margin:10px 0;border-radius:4px}
.verdict.feasible{border-color:#2e7d32;background:#eef7ee}.verdict.infeasible{border-color:#c62828;background:#fdecea}
.verdict.not-assessed,.verdict.not-rated{border-color:#757575;background:#f2f2f2}.verdict .badge{margin-right:8px}
.banner{border:2px solid #c62828;background:#fdecea;padding:10px 14px;margin:12px 0;border-radius:4px}
.banner b{color:#c62828}
.table-wrap{max-width:100%;overflow-x:auto;margin:6px 0 14px}
table{border-collapse:collapse;font-size:.86em}
th,td{border:1px solid #ccc;padding:3px 7px;text-align:right;vertical-align:top}
th{background:#f2f2f2;font-weight:600;text-align:left}td:first-child,td.t{text-align:left}
td{overflow-wrap:normal}
tr:nth-child(even) td{background:#fafafa}
tr.ok td,tr.agrees td{background:#eef7ee}tr.no td,tr.fails td,tr.disagrees td,tr td.bad{background:#fdecea}
tr.differs td{background:#fff3e0}tr.notcomparable td{background:#f2f2f2;color:#555}
tr td.agrees{background:#eef7ee}tr td.differs{background:#fff3e0}
tr td.notcomparable,tr td.na{background:#f2f2f2;color:#555}td.own{font-weight:bold}.nowrap{white-space:nowrap}
table.checks td,table.checks th,#reproduction-body td{text-align:left}
pre{white-space:pre-wrap;background:#f7f7f7;border:1px solid #e2e2e2;padding:8px;font-size:.85em}
figure{margin:10px 0 18px}img{max-width:100%;border:1px solid #ddd}figure img{display:block}
figcaption{font-size:.85em;color:#555}
.note{color:#666;font-size:.88em}.missing{color:#c62828}
nav a{margin-right:12px}
"""

#: The closing tags of every page.
FOOT = "</body></html>"

#: Unit suffixes of snake_case column names and how a header writes them.
_UNITS = {"pct": "%", "kg": "kg", "s": "s", "ms": "ms", "v": "V", "a": "A", "j": "J", "w": "W", "deg": "deg",
          "m": "m", "mm": "mm", "bw": "BW", "nm": "N m", "rad": "rad", "hz": "Hz", "k": "K", "c": "C",
          "rpm": "rpm", "ohm": "ohm", "kgm2": "kg m^2"}
#: Words that are abbreviations in column names.
_WORDS = {"np": "n_p", "ng": "n_g", "rms": "RMS", "grf": "GRF", "ocp": "OCP", "id": "id", "u": "U",
          "i": "I", "cmd": "command", "pct": "%"}
_SNAKE = re.compile(r"^[a-z][a-z0-9]*(_[a-z0-9]+)+$")
_TABLE = re.compile(r"<table\b.*?</table>", re.S)
_TH = re.compile(r"(<th\b[^>]*>)([^<]*)(</th>)")
_BOOL_TD = re.compile(r"(<td\b[^>]*>)(True|False)(</td>)")
_PLAIN_TD = re.compile(r"<td>(?![-+]?(?:\d|\.\d|nan|inf|-?</td>))")  # a cell that does not start with a number


def head(title: str) -> str:
    """The page up to and including ``<body>``: title, viewport and the shared stylesheet."""
    return (f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
            f'<meta name="viewport" content="width=device-width, initial-scale=1">'
            f"<title>{html.escape(title)}</title><style>{STYLESHEET}</style></head><body>")


def banner(title: str, level: str, headline: str, detail: str = "", badges: tuple[tuple[str, str], ...] = ()) -> str:
    """The verdict banner, the first content of every report.

    Parameters
    ----------
    title : str
        The page's heading (inside the banner).
    level : {"good", "bad", "mixed", "neutral"}
        Its colour: every verdict good, a failure or infeasible design, some of each, not assessed.
    headline : str
        The verdict in a sentence, e.g. ``"design INFEASIBLE, margin -0.042"``.
    detail : str
        The binding limit and what decided the verdict (plain text).
    badges : tuple of (str, str)
        ``(css class, text)`` of the badges before the headline (e.g. ``("infeasible", "design INFEASIBLE")``).
    """
    tags = "".join(f'<span class="badge {html.escape(c)}">{html.escape(t)}</span>' for c, t in badges)
    more = f'<p class="detail">{html.escape(detail)}</p>' if detail else ""
    return (f'<header class="verdict-banner {html.escape(level)}" id="verdict-banner"><h1>{html.escape(title)}</h1>'
            f'<p class="headline">{tags}{html.escape(headline)}</p>{more}</header>')


def words(name: str) -> str:
    """A snake_case column name as a header in words: ``peak_abs_current_a`` -> ``peak abs current [A]``
    (``n_p`` and ``n_g``, the lever and gear ratios, stay as they are)."""
    if not _SNAKE.match(name) or name in ("n_p", "n_g"):
        return name
    parts = re.sub(r"(?<![a-z0-9])n_([pg])(?![a-z0-9])", r"n\1", name).split("_")
    unit = ""
    if len(parts) > 1 and parts[-1] in _UNITS:
        unit = f" [{_UNITS[parts.pop()]}]"
    return " ".join(_WORDS.get(p, p) for p in parts) + unit


def yes_no(value: object) -> str:
    """A boolean (or 0 / 1 standing for one) as ``yes`` / ``no``."""
    return "yes" if bool(value) else "no"


def finish(page: str) -> str:
    """Every table in a sideways-scrolling container, snake_case headers in words, True / False as yes / no,
    text cells aligned left and numbers right."""
    def header(match: re.Match) -> str:
        return match.group(1) + html.escape(words(html.unescape(match.group(2))), quote=False) + match.group(3)

    def table(match: re.Match) -> str:
        text = _BOOL_TD.sub(lambda m: m.group(1) + yes_no(m.group(2) == "True") + m.group(3), match.group(0))
        text = _PLAIN_TD.sub('<td class="t">', text)  # text left, numbers right
        return f'<div class="table-wrap">{_TH.sub(header, text)}</div>'

    return _TABLE.sub(table, page)
