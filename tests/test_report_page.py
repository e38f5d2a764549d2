"""The page frame every report shares: the banner first, tables that fit, headers in words, yes / no."""

from __future__ import annotations

import re

import pytest

from biped_ocp.report import page


@pytest.mark.parametrize("name, header", [("peak_abs_current_a", "peak abs current [A]"), ("mass_kg", "mass [kg]"),
                                          ("time_at_voltage_limit_pct", "time at voltage limit [%]"),
                                          ("n_p", "n_p"), ("n_p_hip", "n_p hip"), ("screen_rank", "screen rank"),
                                          ("peak |U| [V]", "peak |U| [V]"), ("motor", "motor")])
def test_headers_in_words(name, header):
    assert page.words(name) == header


def test_finish_wraps_tables_and_writes_words():
    html = page.finish("<p>x</p><table class='a'><tr><th>wall_s</th><th>ok</th></tr>"
                       "<tr><td>1.5</td><td>True</td><td>False</td><td>knee: supply_voltage</td><td>-</td></tr></table>")
    assert html.startswith("<p>x</p><div class=\"table-wrap\"><table class='a'>") and html.endswith("</table></div>")
    assert "<th>wall [s]</th>" in html and "<td>1.5</td>" in html and "<td>-</td>" in html
    assert '<td class="t">yes</td><td class="t">no</td><td class="t">knee: supply_voltage</td>' in html


def test_banner_is_the_first_element_of_a_page():
    text = page.head("t <1>") + page.banner("t <1>", "bad", "design INFEASIBLE", "binding knee",
                                            (("infeasible", "design INFEASIBLE"),)) + page.FOOT
    body = text.split("<body>", 1)[1]
    assert re.match(r'<header class="verdict-banner bad" id="verdict-banner"><h1>t &lt;1&gt;</h1>', body)
    assert '<span class="badge infeasible">design INFEASIBLE</span>' in body and "binding knee" in body
    assert ".table-wrap{max-width:100%;overflow-x:auto" in text
