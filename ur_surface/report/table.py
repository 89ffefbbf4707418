"""Table III as text, the contact table of a run without ground truth, the ordering verdict."""

from __future__ import annotations

from collections.abc import Sequence

from ur_surface.report.errors import TableRow

#: The paper's Table III: estimator -> (pos mean, pos std [mm], angle mean, angle std [deg]).
PAPER_TABLE_III: dict[str, tuple[float, float, float, float]] = {
    "ial": (9.42, 6.00, 5.47, 2.60),
    "rgd": (2.53, 2.97, 3.11, 1.56),
    "rgd-re": (14.20, 9.16, 3.43, 1.77),
}

#: Display names of the estimators, as the paper writes them (others: upper-cased).
DISPLAY_NAME = {"ial": "IAL", "rgd": "RGD", "rgd-re": "RGD-RE", "rgd-n": "RGD-N"}

#: Two means closer than this are a tie in :func:`ordering_verdict`: relative part ...
TIE_RELATIVE = 0.05
#: ... or absolute part, [mm] for the position error and [deg] for the angle error.
TIE_ABSOLUTE = 0.05

#: What the table says where the log has no true normal.
NO_TRUTH = "n/a (no true normal in this log)"


def display_name(estimator: str) -> str:
    """The paper's spelling of an estimator's name (``rgd-re`` -> ``RGD-RE``)."""
    return DISPLAY_NAME.get(estimator, estimator.upper())


def _pm(mean: float | None, std: float | None, width: int = 8) -> str:
    if mean is None or std is None:
        return f"{'n/a':>{width}}   {'':<6}"
    return f"{mean:>{width}.2f} ± {std:<6.2f}"


def format_table(
    rows: Sequence[TableRow],
    paper: dict[str, tuple[float, float, float, float]] | None = PAPER_TABLE_III,
    title: str = "Table III",
) -> str:
    """Table III as text, the paper's values beside the computed ones (``paper=None``: not).

    A row without a true normal shows ``n/a`` in the angle column and a note under the table.
    """
    head = f"{'Estimator':<10} {'Pos. err. [mm]':>17} {'Angl. err. [deg]':>17}"
    if paper is not None:
        head += f"   {'paper pos. [mm]':>16} {'paper angl. [deg]':>17}"
    lines = [title, head, "-" * len(head)]
    for r in rows:
        line = (f"{display_name(r.estimator):<10} {_pm(r.position_mean_mm, r.position_std_mm)} "
                f"{_pm(r.angle_mean_deg, r.angle_std_deg)}")
        if paper is not None:
            p = paper.get(r.estimator)
            line += (f"   {p[0]:>7.2f} ± {p[1]:<6.2f} {p[2]:>8.2f} ± {p[3]:<6.2f}" if p
                     else f"   {'-':>16} {'-':>17}")
        lines.append(line.rstrip())
    for r in rows:
        if r.angle_mean_deg is None:
            lines.append(f"{display_name(r.estimator)} ({r.run or r.estimator}): angle error: "
                         f"{NO_TRUTH}")
    return "\n".join(lines)


def _opt(value: float | None, fmt: str) -> str:
    return "n/a" if value is None else format(value, fmt)


def format_contact_table(rows: Sequence[TableRow]) -> str:
    """What every follow log shows, with or without ground truth, as a table.

    The force along the estimated normal against the desired force, the tool's tilt, the
    estimate's turn rate, and the ticks the estimate was held (no excitation) or the sample
    refused.
    """
    head = (f"{'Run':<22} {'Normal force [N]':>17} {'desired':>8} {'tilt end/max [deg]':>19} "
            f"{'turn [deg/s]':>12} {'held':>7} {'refused':>8}")
    lines = ["Contact and estimate (follow phase)", head, "-" * len(head)]
    for r in rows:
        held = f"{100.0 * r.held_ticks / r.n_ticks:.1f} %" if r.n_ticks else "n/a"
        tilt = f"{_opt(r.tilt_end_deg, '.2f')} / {_opt(r.tilt_max_deg, '.2f')}"
        lines.append(
            f"{(r.run or r.estimator)[:22]:<22} {_pm(r.force_mean_n, r.force_std_n)} "
            f"{_opt(r.desired_force_n, '.1f'):>8} {tilt:>19} "
            f"{_opt(r.turn_rate_mean_deg_s, '.3f'):>12} {held:>7} {r.refused_ticks:>8d}"
        )
    for r in rows:
        if r.normal_end_base is not None:
            moved = ("" if r.estimate_moved_deg is None
                     else f", {r.estimate_moved_deg:.2f}° from its initial guess")
            n = ", ".join(f"{round(v, 4) + 0.0:.4f}" for v in r.normal_end_base)  # no -0.0
            lines.append(f"{r.run or r.estimator}: estimated normal at the end [{n}] (base)"
                         f"{moved}")
    for r in rows:
        if r.ended:
            lines.append(f"{r.run or r.estimator}: {r.ended}, after {r.follow_s:.2f} s of "
                         "following; its rows cover only that time")
    return "\n".join(lines)


def _clearly_lower(a: float, b: float) -> bool:
    """``a`` below ``b`` by more than the tie tolerance."""
    return b - a > max(TIE_ABSOLUTE, TIE_RELATIVE * min(abs(a), abs(b)))


def ordering_verdict(rows: Sequence[TableRow]) -> str:
    """Say whether RGD has the lowest mean position and angle error of the paper's estimators.

    ``"yes"``, ``"no"`` (with the first estimator RGD does not clearly beat) or ``"n/a"`` (with
    why: RGD or every other paper estimator missing, or an angle error unknown). Differences
    within :data:`TIE_RELATIVE` of the smaller mean or :data:`TIE_ABSOLUTE` (mm, deg) are ties,
    and a tie is not "lowest". Estimators not in the paper's Table III are not compared.
    """
    by = {r.estimator: r for r in rows}
    others = [r for k, r in by.items() if k != "rgd" and k in PAPER_TABLE_III]
    if "rgd" not in by or not others:
        return "n/a (needs RGD and at least one of the paper's other estimators)"
    rgd = by["rgd"]
    if rgd.angle_mean_deg is None or any(r.angle_mean_deg is None for r in others):
        return "n/a (no true normal: the angle errors are unknown)"
    for r in others:
        for what, a, b in (("position", rgd.position_mean_mm, r.position_mean_mm),
                           ("angle", rgd.angle_mean_deg, r.angle_mean_deg)):
            if not _clearly_lower(a, b):
                tie = "ties with" if abs(a - b) <= max(TIE_ABSOLUTE, TIE_RELATIVE * min(a, b)) \
                    else "is above"
                return f"no (RGD {tie} {display_name(r.estimator)} in {what} error)"
    return "yes"


def ordering_line(rows: Sequence[TableRow]) -> str:
    """The verdict as the one line ``report`` and ``sim`` print, with its tolerance."""
    return (f"RGD lowest in both errors (the paper's ordering; a difference under "
            f"{100 * TIE_RELATIVE:g} % or {TIE_ABSOLUTE:g} mm / {TIE_ABSOLUTE:g} deg is a tie): "
            f"{ordering_verdict(rows)}")


def ordering_matches_paper(rows: Sequence[TableRow]) -> bool:
    """True when :func:`ordering_verdict` says ``yes``."""
    return ordering_verdict(rows) == "yes"
