"""What every report figure shares: styles, file names per run, the subtitle, saving.

Figures are drawn with matplotlib's Agg backend (no display needed).
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ur_surface.report.errors import RunErrors
from ur_surface.report.table import display_name

# line styles as well as colours: runs that coincide (e.g. two estimators that barely adapt)
# stay visible, the wide one under the narrow one
_STYLES = {
    "ial": {"color": "tab:blue", "lw": 2.6, "ls": "-"},
    "rgd": {"color": "tab:orange", "lw": 1.4, "ls": "-"},
    "rgd-re": {"color": "tab:purple", "lw": 1.2, "ls": (0, (4, 2))},
    "rgd-n": {"color": "tab:green", "lw": 1.2, "ls": "-"},
    "fusion": {"color": "tab:red", "lw": 1.2, "ls": "-"},
}
#: Figure titles: size of the subtitle's font [pt].
SUBTITLE_SIZE = 8


def pyplot():
    """matplotlib.pyplot on the Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


#: Dash patterns of several logs of one estimator in one figure.
_DASHES = ("-", (0, (5, 2)), (0, (1, 1.5)), (0, (6, 2, 1, 2)), (0, (2, 3)))
#: Colours of the estimators without a fixed style (none of the fixed styles' colours).
_OTHER_COLOURS = ("tab:brown", "tab:pink", "tab:olive", "tab:cyan", "tab:gray")


def style(run: RunErrors, runs: Sequence[RunErrors], scale: float = 1.0) -> dict:
    """Line style of ``run`` among ``runs``: the estimator's colour, a dash pattern per run.

    The colour is fixed per estimator (the same in every figure; an estimator without one gets
    a colour from its name); runs that share an estimator (two logs of RGD) keep its colour
    with a dash pattern each.
    """
    other = {"color": _OTHER_COLOURS[_stable_index(run.label) % len(_OTHER_COLOURS)],
             "lw": 1.2, "ls": "-"}
    st = dict(_STYLES.get(run.label, other))
    same = [r for r in runs if r.label == run.label]
    if len(same) > 1:  # the estimator's colour, one dash pattern per log
        k = next((j for j, r in enumerate(same) if r is run), 0)
        st.update(lw=1.4, ls=_DASHES[k % len(_DASHES)])
    st["lw"] *= scale
    return st


def _stable_index(label: str) -> int:
    return int(hashlib.sha1(label.encode()).hexdigest()[:8], 16)


def name(run: RunErrors, runs: Sequence[RunErrors]) -> str:
    """Legend name: the estimator, with the log's stem when two runs share an estimator."""
    same = sum(r.label == run.label for r in runs) > 1
    base = f"{display_name(run.label)} ({run.stem})" if same and run.stem else display_name(
        run.label)
    if run.fault_name and run.t.size:
        base += f", {run.fault_name} after {float(run.t[-1]):.1f} s"
    return base


def figure_prefix(runs: Sequence[RunErrors]) -> str:
    """File-name prefix of a report's figures: the log stem(s), e.g. ``paper_rgd_``.

    Runs thus never overwrite each other's figures. Several logs: the stems joined by ``+``
    after their common prefix, ``paper_ial+rgd_``, shortened with a hash when long.
    """
    stems = [r.stem or r.label for r in runs]
    joined = "+".join(stems)
    common = os.path.commonprefix(stems) if len(stems) > 1 else ""  # noqa: RUF071
    common = common[: common.rfind("_") + 1]  # whole words: paper_ial, paper_rgd -> paper_
    if common and all(len(s) > len(common) for s in stems):
        joined = common + "+".join(s[len(common):] for s in stems)
    if len(joined) > 60:
        digest = hashlib.sha1(joined.encode()).hexdigest()[:8]
        joined = f"{stems[0]}+{len(stems) - 1}more-{digest}"
    return f"{joined}_" if joined else ""


def follow_span(runs: Sequence[RunErrors]) -> float:
    """The longest follow phase drawn [s]."""
    return max((float(r.t[-1]) for r in runs if r.t.size), default=0.0)


def _gains(run: RunErrors) -> str:
    gains = run.config.estimator_gains if run.config else {}
    if not gains:
        return f"{display_name(run.label)}: gains not in the log"
    greek = {"gamma": "\u03b3", "beta": "\u03b2"}
    return f"{display_name(run.label)} " + ", ".join(
        f"{greek.get(k, k)} = {v if isinstance(v, str) else format(v, 'g')}"
        for k, v in gains.items())


def subtitle(runs: Sequence[RunErrors], caption: str = "") -> str:
    """The line under every title: path speed, plate motion, estimator gains (and a caption)."""
    parts = [caption] if caption else []
    speeds = [r.path_speed for r in runs if np.isfinite(r.path_speed)]
    if speeds:
        parts.append(f"path speed {1e3 * float(np.median(speeds)):.1f} mm/s")
    cfg = runs[0].config if runs else None
    if cfg and cfg.plate_amplitude is not None and cfg.plate_frequency is not None:
        parts.append(f"plate tilting ±{np.degrees(cfg.plate_amplitude):.1f}° at "
                     f"{cfg.plate_frequency:.3f} Hz")
    elif runs and all(r.truth is None for r in runs):
        parts.append("surface motion unknown")
    if cfg is not None:
        parts.append(f"feed-forward {1e3 * cfg.feedforward_time:.1f} ms"
                     if cfg.feedforward_time > 0
                     else "feed-forward off")
    parts.extend(_gains(r) for r in _unique_labels(runs))
    return _wrap(parts, 110)


def _wrap(parts: Sequence[str], width: int) -> str:
    """``parts`` joined by `` | ``, broken into lines of about ``width`` between parts."""
    lines: list[str] = []
    for part in parts:
        if lines and len(lines[-1]) + 3 + len(part) <= width:
            lines[-1] += " | " + part
            continue
        lines.append("")
        for piece in part.split(", "):  # a long part (many gains) breaks between its items
            if lines[-1] and len(lines[-1]) + 2 + len(piece) > width:
                lines[-1] += ","
                lines.append(piece)
            else:
                lines[-1] += (", " if lines[-1] else "") + piece
    return "\n".join(lines)


def _unique_labels(runs: Sequence[RunErrors]) -> list[RunErrors]:
    seen, out = set(), []
    for r in runs:
        if r.label not in seen:
            seen.add(r.label)
            out.append(r)
    return out


def set_titles(fig, ax, title: str, runs: Sequence[RunErrors], caption: str = "") -> None:
    """The figure's title on ``ax`` and the subtitle above it."""
    ax.set_title(f"{title}\n{subtitle(runs, caption)}", fontsize=9)


def legend_outside(ax) -> None:
    """The legend right of the axes, never over the curves."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0.0)


def save(fig, path: Path) -> Path:
    """Write ``fig`` as PNG and close it."""
    plt = pyplot()
    fig.tight_layout()
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path
