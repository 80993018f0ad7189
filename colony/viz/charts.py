"""Small time-series charts as inline SVG, for the interactive page.

A chart is a string of SVG, built in well under a millisecond however long the run: the page
redraws its three charts (foragers by state, food delivered, coverage) every frame, where a
matplotlib figure each would cost tens of milliseconds. Long series are thinned to at most
`MAX_POINTS` points per line (every k-th step, always the last one).

The axes make sense from step 0: the x axis spans at least `MIN_STEPS` steps and the y axis
starts at 0 and reaches at least the chart's own top (``y_max``), so a run that has just begun
shows a point at the left of a real frame, not a line centred in an arbitrary range.
"""

from __future__ import annotations

import html
import math
from collections.abc import Sequence
from dataclasses import dataclass

from matplotlib.ticker import MaxNLocator

__all__ = ["MAX_POINTS", "MIN_STEPS", "Series", "line_chart"]

MAX_POINTS = 150
MIN_STEPS = 10

_W, _H = 360, 200  # the SVG's own coordinates; it scales to its box
_LEFT, _RIGHT, _TOP, _BOTTOM = 44, 10, 26, 30


@dataclass(frozen=True)
class Series:
    """One line of a chart: its label, its colour and its value at steps 0, 1, 2, ..."""

    label: str
    color: str
    values: Sequence[float]


def _ticks(top: float) -> list[float]:
    ticks = MaxNLocator(nbins=4, integer=top >= 4).tick_values(0.0, top)
    return [float(t) for t in ticks if -1e-9 <= t <= top * (1 + 1e-9)]


def _label(value: float, percent: bool) -> str:
    if percent:
        return f"{value:.0%}"
    return f"{value:.0f}" if float(value).is_integer() else f"{value:g}"


def line_chart(
    title: str,
    series: Sequence[Series],
    *,
    y_max: float = 1.0,
    percent: bool = False,
    legend: bool = True,
) -> str:
    """An SVG line chart of `series` over the steps.

    Args:
        title: The title, at the top.
        series: The lines; all start at step 0 (they may differ in length).
        y_max: The least top of the y axis (it grows to the data's maximum).
        percent: Label the y axis in percent (values are fractions).
        legend: Name the lines under the title (a one-line chart names itself in its title).

    Returns:
        The ``<svg>`` element as a string.
    """
    n = max((len(s.values) for s in series), default=0)
    x_top = float(max(MIN_STEPS, n - 1))
    top = max([float(y_max)] + [float(max(s.values)) for s in series if len(s.values)])
    top = top if top > 0 and math.isfinite(top) else 1.0
    if not percent:
        top = float(MaxNLocator(nbins=4, integer=top >= 4).tick_values(0.0, top)[-1])
    pw, ph = _W - _LEFT - _RIGHT, _H - _TOP - _BOTTOM

    def sx(step: float) -> float:
        return _LEFT + pw * step / x_top

    def sy(value: float) -> float:
        return _TOP + ph * (1.0 - min(max(value, 0.0), top) / top)

    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {_W} {_H}" '
        f'width="100%" role="img" aria-label="{html.escape(title)}" '
        'style="font-family:sans-serif;font-size:11px;max-height:220px">',
        f'<text x="{_LEFT}" y="14" font-size="12" font-weight="bold">{html.escape(title)}</text>',
    ]
    for t in _ticks(top):
        y = sy(t)
        parts.append(
            f'<line x1="{_LEFT}" y1="{y:.1f}" x2="{_W - _RIGHT}" y2="{y:.1f}" stroke="#ddd"/>'
            f'<text x="{_LEFT - 4}" y="{y + 4:.1f}" text-anchor="end" fill="#444">'
            f"{_label(t, percent)}</text>"
        )
    for t in _ticks(x_top):
        x = sx(t)
        parts.append(
            f'<line x1="{x:.1f}" y1="{_TOP + ph}" x2="{x:.1f}" y2="{_TOP + ph + 4}" '
            f'stroke="#444"/><text x="{x:.1f}" y="{_TOP + ph + 16}" text-anchor="middle" '
            f'fill="#444">{t:.0f}</text>'
        )
    parts.append(
        f'<polyline points="{_LEFT},{_TOP} {_LEFT},{_TOP + ph} {_W - _RIGHT},{_TOP + ph}" '
        'fill="none" stroke="#444"/>'
        f'<text x="{_W - _RIGHT}" y="{_H - 2}" text-anchor="end" fill="#444">step</text>'
    )
    for s in series:
        values = list(s.values)
        if not values:
            continue
        k = max(1, math.ceil(len(values) / MAX_POINTS))
        idx = list(range(0, len(values), k))
        if idx[-1] != len(values) - 1:
            idx.append(len(values) - 1)
        pts = " ".join(f"{sx(i):.1f},{sy(float(values[i])):.1f}" for i in idx)
        parts.append(
            f'<polyline points="{pts}" fill="none" stroke="{s.color}" stroke-width="1.8" '
            'stroke-linejoin="round"/>'
        )
        if len(idx) == 1:  # one point: a dot, so that step 0 shows something
            parts.append(
                f'<circle cx="{sx(0):.1f}" cy="{sy(float(values[0])):.1f}" r="2.5" '
                f'fill="{s.color}"/>'
            )
    if legend:
        x = _LEFT + 2
        for s in series:
            label = html.escape(s.label)
            parts.append(
                f'<rect x="{x}" y="{_TOP - 8}" width="9" height="3" fill="{s.color}"/>'
                f'<text x="{x + 12}" y="{_TOP - 3}" font-size="9.5">{label}</text>'
            )
            x += 16 + 5.6 * len(s.label)
    parts.append("</svg>")
    return "".join(parts)
