"""The comparison report's sections on stability: the paper's continuous analysis and the digital loop's designs."""

from __future__ import annotations

from ..util.report import fmt, markdown_table

__all__ = ["stability_section", "digital_section"]


def stability_section(stability: dict) -> list[str]:
    """The report's lines on the hybrid's PD: Routh (eq 48, Table 3), the sampled loop's lowest rates and,
    where the study ran it, the digital loop's designs (:func:`digital_section`).

    Parameters
    ----------
    stability : dict
        :func:`exo_pin.stability.stability_report`, with ``digital`` (:func:`exo_pin.controllers.tuning.digital_report`)
        for a digital study.

    Returns
    -------
    list of str
        Markdown lines.
    """
    rows = [[j["joint"], j["m_min"], j["m_max"], f"{j['min_rate_hz']:,.0f}"] for j in stability["joints"]]
    return ["## Stability of the hybrid's PD", "",
            f"Continuous time (eq 48, Table 3): s^2 + {stability['kv']:g} s + {stability['kp']:g}, Routh first "
            "column " + ", ".join(f"{r[0]:g}" for r in stability["routh"]) + ": stable for any positive gains.", "",
            "Sampled at a rate with a zero-order hold, per joint at its lightest posture over the range of motion:", "",
            markdown_table(["joint", "min M_jj (kg m^2)", "max M_jj", "lowest stable rate (Hz)"], rows), "",
            f"Coupled leg (lambda_min(M) = {fmt(stability['coupled']['lambda_min'])} kg m^2): lowest stable rate "
            f"{stability['coupled']['min_rate_hz']:,.0f} Hz.", ""] + (
        digital_section(stability["digital"]) if "digital" in stability else [])


def digital_section(d: dict) -> list[str]:
    """The report's lines on the digital designs: per joint the gains, margins and lowest stable rate.

    Parameters
    ----------
    d : dict
        :func:`exo_pin.controllers.tuning.digital_report`.

    Returns
    -------
    list of str
        Markdown lines.
    """
    st = d["setting"]
    rows = [[j["joint"], fmt(j["m_min"]), fmt(j["m_max"]), f"{j['bandwidth']:.1f}", f"{j['damping']:g}", fmt(j["kp"]),
             fmt(j["kv"]), f"{j['margins_light']['gain_margin']:.2f} / {j['margins_light']['phase_margin_deg']:.0f}",
             f"{j['margins_heavy']['gain_margin']:.2f} / {j['margins_heavy']['phase_margin_deg']:.0f}",
             f"{j['min_rate_hz']:,.0f}", f"{j['paper_gains_spectral_radius']:.3f}"] for j in d["joints"]]
    u = d["unit"]
    return ["### The digital loop", "",
            f"Sampled at {st['control_rate_hz']:g} Hz with a zero-order hold, {st['delay_ticks']} tick(s) of delay, "
            f"encoder {st['encoder_bits'] or 'exact'} bits, velocity: {st['velocity']}"
            + (f" at {st['velocity_filter_hz']:g} Hz" if st["velocity_filter_hz"] else "") + ". Each joint's PD "
            f"(hybrid, pd, pd_gravity; adaptive's K_D, Lambda) is designed for gain margin >= {d['gain_margin_floor']:g} "
            f"and phase margin >= {d['phase_margin_floor_deg']:g} deg at its lightest and heaviest inertia "
            "(exo_pin.controllers.tuning.digital_setting); the last column is the paper's Kp 3000 / Kv 250 in the same "
            "loop at the lightest inertia (above 1: unstable).", "",
            markdown_table(["joint", "min 1/(M^-1)_jj", "max M_jj", "w (rad/s)", "zeta", "Kp (N m/rad)", "Kv (N m s/rad)",
                            "GM / PM light", "GM / PM heavy", "lowest stable rate (Hz)", "paper gains: |z|max"], rows),
            "", "ctc and mrctc get the same error dynamics per joint in acceleration units, kp = w^2, kv = 2 zeta w "
            "(the model cancels the inertia), smc the same polynomial as (p + Lambda)(p + omega); lqr: dlqr with the "
            f"delay as states. A unit inertia alone would stand w = {u['bandwidth']:.1f} rad/s "
            f"(lowest stable rate {u['min_rate_hz']:,.0f} Hz).", ""]
