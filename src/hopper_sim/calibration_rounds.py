"""The sequential calibration's steps in the workflow: the campaign's plan of each round with the
analysis' fit of its runs.

``write_round`` is the checkpoint of one round (fit every run so far, write what the next round
runs: ``campaign.next_round``); ``run_sequential_calibration`` the calibrate rule's work once the
rounds are done (tables and the calibrated preset with its header). The fits themselves are
``analysis.calibration``'s; the runs and their scenes are ``campaign``'s. This module sits above
both, so that neither imports the other's caller.
"""

from __future__ import annotations

import subprocess
import textwrap
from pathlib import Path

import pandas as pd
import yaml

import hopper_sim

from . import campaign
from .analysis import calibration as cal


def _sequential_fit(cfg, proposals, n_draws, checks=False):
    """(settings, observations, fit) of every run of round 0 and the rounds ``proposals`` ask for;
    with ``checks`` (the final fit, the last proposal done) the checks' runs at its estimate too."""
    s = campaign.sequential_settings(cfg)
    calib = cfg["calibration"]
    listing = pd.DataFrame(campaign.sequential_listing(cfg, proposals, checks))
    obs = cal.sequential_observations(listing, s["name"], calib.get("observable", "flowing_time"), s["window"]["wake"])
    cases = pd.DataFrame([c for c in campaign.calibration_cases(cfg) if checks or c["role"] == "fit"])
    cases = cases.astype({"angle": float, "opening": float})
    fit = cal.fit_sequential(obs, s["name"], s["bounds"], cases, s["discrepancy"], s["seed_scatter"], n_draws=n_draws)
    return s, obs, fit


def write_round(cfg, round_no, previous, out):
    """The checkpoint of round ``round_no``: fit every run so far (rounds 0 .. round_no, the
    earlier rounds' proposal files ``previous`` in order) and write the next round's proposal
    (``campaign.next_round``) to ``out`` (YAML)."""
    proposals = [yaml.safe_load(Path(p).read_text()) for p in previous]
    _, obs, fit = _sequential_fit(cfg, proposals, n_draws=int(cfg["calibration"].get("bootstrap", 200)))
    nxt = campaign.next_round(cfg, round_no, fit, proposals)
    cens = obs[obs.censored]
    nxt["censored_runs"] = [dict(path=str(r["path"]), status=str(r["status"]), bound_g_s=float(r["bound"]))
                            for r in cens.to_dict("records")]
    Path(out).write_text(
        f"# Round {round_no} of the sequential calibration (hopper_sim.campaign.next_round): the fit of\n"
        f"# every run of rounds 0-{round_no} and what round {round_no + 1} runs (done: nothing more).\n"
        + yaml.safe_dump(nxt, sort_keys=False, width=100))
    print(f"round {round_no}: {fit.names[0]} = {fit.estimate[fit.names[0]]:.4g} "
          f"[{fit.interval[fit.names[0]][0]:.4g}, {fit.interval[fit.names[0]][1]:.4g}], "
          f"chi2/dof {fit.chi2 / fit.dof:.2f} ({fit.chi2_scatter_only / fit.dof:.1f} on the seed scatter alone); "
          + ("done: " if nxt["done"] else f"next: {nxt['points']}; ") + nxt["reason"])
    return nxt


def _git_commit():
    try:
        res = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], capture_output=True, text=True,
                             cwd=Path(__file__).resolve().parent, timeout=10)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True,
                               text=True, cwd=Path(__file__).resolve().parent, timeout=10).stdout.strip()
        return (res.stdout.strip() + (" (with local changes)" if dirty else "")) if res.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        return None


def sequential_header(cfg, fit, rounds, code=None, command=None) -> str:
    """The calibrated preset's header: the command that made it, the design as it ran (rounds,
    points, seeds, cases), the estimate with its interval and chi^2, and the code (package
    version, git commit, physics and analysis fingerprints)."""
    s = campaign.sequential_settings(cfg)
    name = fit.names[0]
    lo, hi = fit.interval[name]
    obs = fit.observations
    points = sorted(set(obs[name].astype(float)))
    c = fit.cases
    cases = ", ".join(f"{a:g} deg / {100 * d:g} cm{'' if r == 'fit' else ' (check)'}"
                      for a, d, r in zip(c.angle, c.opening, c.role))
    per_case = "; ".join(f"{a:g}/{100 * d:g} cm: {p:.1f} g/s (experiment {t:.1f})"
                         for a, d, p, t in zip(c.angle, c.opening, c.prediction, c.target))
    mu_p = (cfg["calibration"].get("model") or {}).get("plates", {}).get("friction")
    product = (f"; mu_p kappa = {mu_p * fit.estimate[name]:.4g} [{mu_p * lo:.4g}, {mu_p * hi:.4g}]"
               if name == "plates.wedge" and mu_p is not None else "")
    last = rounds[-1] if rounds else {}
    lines = [
        "Written by the workflow, never by hand (hopper_sim.calibration_rounds.run_sequential_calibration):",
        f"  {command or 'snakemake -j2 calibrate --configfile <config files>'}",
        "  then: snakemake -j1 calibrated_config --configfile <the same files> (copies it to config/calibrated.yaml)",
        f"Design: sequential, {name} on a log scale in [{s['bounds'][0]:g}, {s['bounds'][1]:g}]; {len(rounds)} round(s), "
        f"{len(points)} points ({', '.join(f'{v:.4g}' for v in points)}), {len(obs)} runs "
        f"({int(obs.censored.sum())} censored); cases {cases}; "
        f"discrepancy {fit.discrepancy:g}; stopped: {last.get('reason', '')}",
        f"Estimate: {name} = {fit.estimate[name]:.4g}, 95 % interval [{lo:.4g}, {hi:.4g}]{product}; "
        f"chi2/dof = {fit.chi2 / fit.dof:.2f} ({fit.chi2_scatter_only / fit.dof:.1f} on the seed scatter alone)",
        f"Predicted: {per_case}",
        f"Code: hopper_sim {getattr(hopper_sim, '__version__', '?')}, commit {_git_commit() or 'unknown'}"
        + (f", physics {code['physics']}, analysis {code['analysis']}" if code else ""),
    ]
    out = []
    for line in lines:
        out += textwrap.wrap(line, 98, subsequent_indent="  ") or [""]
    return "".join(f"# {line}\n" for line in out)


def run_sequential_calibration(cfg, round_files, parameters, points, fidelity, preset, observations_out=None,
                               code=None, command=None) -> cal.SequentialCalibration:
    """The calibrate rule's work for a sequential design: the fit of every run of the rounds
    (``round_files``: each round's proposal, the last one done), written as the parameter,
    point and fidelity tables and the calibrated preset with its header (``sequential_header``)."""
    rounds = [yaml.safe_load(Path(p).read_text()) for p in round_files]
    _, _, fit = _sequential_fit(cfg, rounds, n_draws=int(cfg["calibration"].get("bootstrap", 200)), checks=True)
    fits = {"all": fit}
    cal.parameter_table(fits).to_csv(parameters, index=False)
    pts = cal.point_table(fits)
    pts.to_csv(points, index=False)
    if observations_out is not None:
        fit.observations.to_csv(observations_out, index=False)
    cal.fidelity_table(fit).to_csv(fidelity, index=False)
    body = yaml.safe_dump(cal.calibrated_preset(cfg, fit), sort_keys=False, allow_unicode=True, width=100)
    Path(preset).write_text(sequential_header(cfg, fit, rounds, code, command)
                            + "# snakemake -j2 --configfile THIS_FILE runs it.\n" + body)
    return fit
