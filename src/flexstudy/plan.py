"""The files a checked study configuration produces and reads.

:class:`Plan` answers, for the studies of a configuration (after
:func:`flexstudy.config.check_config`), which files each stage writes
(``results/<study>/<stage>/<case>.parquet``, ``results/tables/<name>.<ext>``,
``results/figures/<name>.png``, see ``docs/data-contract.md``), which stage files each table and
figure reads, and the per-case settings every job is given.  It depends on the configuration only,
never on which files exist, so the set of jobs is fixed before any of them runs.

The workflow (``workflow/rules/*.smk``) builds one plan per run and takes its targets, inputs and
params from it; the plan itself knows nothing of Snakemake.

>>> from flexstudy.config import check_config
>>> import yaml
>>> config = yaml.safe_load(open("config/config.yaml"))          # doctest: +SKIP
>>> plan = Plan(config["studies"], check_config(config))         # doctest: +SKIP
>>> plan.case_files("gains", plan.cases_of(["single_link"]))[0]  # doctest: +SKIP
'results/single_link/gains/2pi.parquet'
"""

from __future__ import annotations

from .config import resolve_schedule, resolve_study
from .papers.reference import PAPERS
from .report.plots.labels import arm_labels
from .report.plots.registry import figure_kind
from .report.tables import TABLE_KINDS

__all__ = ["Plan"]


class Plan:
    """Targets, inputs and per-case settings of the studies of one configuration.

    Parameters
    ----------
    studies : dict
        ``config["studies"]``, checked (:func:`flexstudy.config.check_config`).
    arms : dict
        ``{study: ArmModel}``, as :func:`~flexstudy.config.check_config` returns it.

    The settings returned by :meth:`case_settings` are computed once per case and shared: read them,
    do not modify them.
    """

    def __init__(self, studies: dict, arms: dict):
        self.studies = studies
        self.arms = arms
        self._settings: dict = {}
        st = studies
        #: studies taking part in the optional analyses
        self.map_studies = [sid for sid, s in st.items() if "stability_map" in s]
        self.sweep_studies = [sid for sid, s in st.items() if "omega_sweep" in s]
        # the nonlinear check: a study's `nonlinear: {enabled, ...}` is optional; absent means enabled (the
        # schema's default) with the settings of flexstudy.response.nonlinear.nonlinear_settings, which the job applies
        self.verification_studies = [sid for sid, s in st.items() if (s.get("nonlinear") or {}).get("enabled", True)]
        self.verification_cases = self.cases_of(self.verification_studies)
        # model fidelity: every study whose arm is a single_link model, unless `fidelity: {enabled: false}`
        self.fidelity_studies = [sid for sid, s in st.items()
                                 if arms[sid].kind == "single_link" and (s.get("fidelity") or {}).get("enabled", True)]
        self.fidelity_cases = self.cases_of(self.fidelity_studies)
        self.hifi_files = self.case_files("hifi", self.fidelity_cases)
        #: studies with a closed-loop mode-convergence check (target closed_loop_modes, not in the default run)
        self.closed_loop_mode_studies = [sid for sid, s in st.items() if s.get("closed_loop_modes")]
        # the closed loop's own periodic orbit: every case of a study unless `orbits: {enabled: false}`
        self.orbit_studies = [sid for sid, s in st.items() if (s.get("orbits") or {}).get("enabled", True)]
        self.orbit_cases = self.cases_of(self.orbit_studies)
        self.table_studies = [sid for sid, s in st.items() if s.get("tables")]
        self.figure_studies = [sid for sid, s in st.items() if s.get("figures")]
        self.schedule_studies = [sid for sid in st if "schedule" in st[sid]]
        self.robust_studies = [sid for sid in st if self.robust_cases(sid)]
        self.fastest_studies = [sid for sid in st if "fastest_decay" in st[sid]
                                and (st[sid]["fastest_decay"] or {}).get("enabled", True)]

    # -- lookups -----------------------------------------------------------------------------------

    def arm_file(self, study: str) -> str:
        return self.studies[study]["arm"]

    def case_settings(self, study: str, case: str) -> dict:
        """:func:`flexstudy.config.resolve_study` of one case, computed once (shared: read only)."""
        key = (study, case)
        out = self._settings.get(key)
        if out is None:
            out = self._settings[key] = resolve_study(self.studies[study], case)
        return out

    def paper_gains(self, study: str, case: str):
        """The gains the study's paper prints for a case (``flexstudy.papers.reference``), else None."""
        ref = PAPERS.get(self.studies[study].get("reference"), {})
        return ref.get("gains", {}).get(case)

    def study_of(self, kind: str, name: str):
        """``(study, spec)`` of the table or figure ``name`` (``kind``: ``"tables"`` or ``"figures"``)."""
        for sid, st in self.studies.items():
            if name in st.get(kind, {}):
                return sid, st[kind][name]
        raise ValueError(f"no study defines {kind} {name!r}")

    def has_transient(self, study: str, case: str) -> bool:
        return self.case_settings(study, case)["transient"] is not None

    def cases_of(self, sids) -> list:
        """(study, case) pairs of the given studies, in configuration order."""
        return [(sid, cid) for sid in sids for cid in self.studies[sid]["cases"]]

    @staticmethod
    def case_files(stage: str, pairs) -> list:
        return [f"results/{sid}/{stage}/{cid}.parquet" for sid, cid in pairs]

    # -- targets -----------------------------------------------------------------------------------

    def study_targets(self) -> list:
        """The compute stages of every case, and the configured tables and figures."""
        out = []
        for sid, st in self.studies.items():
            out.append(f"results/{sid}/modal_constants.parquet")
            for cid in st["cases"]:
                for stage in ("gains", "floquet", "periodic", "inverse"):
                    out.append(f"results/{sid}/{stage}/{cid}.parquet")
                if self.has_transient(sid, cid):
                    out.append(f"results/{sid}/transient/{cid}.parquet")
            for name in st.get("tables", {}):
                out += [f"results/tables/{name}.{ext}" for ext in ("parquet", "md", "html")]
            for name in st.get("figures", {}):
                out.append(f"results/figures/{name}.png")
        return out

    def maps_targets(self) -> list:
        """Stability maps per case and Omega sweeps per study, with their figures."""
        out = []
        for sid in self.map_studies:
            out += self.case_files("stability", self.cases_of([sid]))
        out += [f"results/{sid}/omega_sweep.parquet" for sid in self.sweep_studies]
        for sid in self.studies:
            out += self.map_figure_outputs(sid)
        return out

    def verification_targets(self) -> list:
        if not self.verification_cases:
            return []
        return ["results/tables/verification.parquet", "results/tables/verification.md",
                "results/tables/verification.html"]

    def fidelity_targets(self) -> list:
        if not self.fidelity_cases:
            return []
        return self.case_files("fidelity", self.fidelity_cases) + [
            "results/tables/fidelity.parquet",
            "results/tables/fidelity.md",
            "results/tables/fidelity.html",
            "results/tables/mode_convergence.parquet",
            "results/tables/mode_convergence.md",
            "results/tables/mode_convergence.html",
            "results/figures/mode_convergence.png",
        ]

    def hifi_targets(self) -> list:
        """The optional high-fidelity reference (target `hifi`, needs Exudyn)."""
        if not self.fidelity_cases:
            return []
        return self.hifi_files + ["results/tables/fidelity_hifi.parquet", "results/tables/fidelity_hifi.md",
                                  "results/tables/fidelity_hifi.html"]

    def continuations(self) -> list:
        """``(study, name, spec)`` of every configured continuation, in configuration order."""
        return [(sid, name, spec) for sid, s in self.studies.items()
                for name, spec in (s.get("continuations") or {}).items()]

    def continuation_start(self, study: str, spec: dict) -> float:
        """Omega/pi at the start of a continuation: its own ``omega_over_pi``, else its case's."""
        if "omega_over_pi" in spec:
            return float(spec["omega_over_pi"])
        return self.case_settings(study, spec["case"])["omega"] / 3.141592653589793

    @staticmethod
    def continuation_files(study: str, name: str) -> dict:
        base = f"results/{study}/continuation/{name}"
        return {"branch": f"{base}.parquet", "bifurcations": f"{base}_bifurcations.parquet",
                "figure": f"results/figures/{study}_continuation_{name}.png"}

    def orbit_figures(self, study: str) -> dict:
        """The orbit stage's figures of a study: ``{output name: (file, report labels)}``, the deflection figure
        (when the study computes orbits) and one per continuation."""
        out = {}
        if study in self.orbit_studies:
            f = f"results/figures/{study}_orbit_deflection.png"
            out["deflection"] = (f, {"analysis": "orbit deflection", "study": study, "output": "figure",
                                     "file": f.rsplit("/", 1)[1]})
        for sid, name, _ in self.continuations():
            if sid == study:
                f = self.continuation_files(sid, name)["figure"]
                out[f"continuation_{name}"] = (f, {"analysis": f"continuation {name}", "study": sid,
                                                   "output": "figure", "file": f.rsplit("/", 1)[1]})
        return out

    def continuation_figures(self, study: str) -> list:
        """What the figure job draws for each continuation of a study: name, branch and bifurcation files,
        title and parameter label."""
        out = []
        for sid, name, spec in self.continuations():
            if sid == study:
                files = self.continuation_files(sid, name)
                out.append({"name": name, "branch": files["branch"], "bifurcations": files["bifurcations"],
                            "title": f"{sid}, {name}: |μ|max of the orbit and linearized |ρ|max along "
                                     f"{spec['parameter']}",
                            "label": "Ω/π" if spec["parameter"] == "omega_over_pi" else spec["parameter"]})
        return out

    def figure_studies_of_orbits(self) -> list:
        """Studies with an orbit-stage figure job: those that compute orbits or continue them."""
        conts = {sid for sid, _, _ in self.continuations()}
        return [sid for sid in self.studies if sid in self.orbit_studies or sid in conts]

    def orbit_targets(self) -> list:
        """Orbits per case, the table "linearized vs orbit", one deflection figure per study, and the
        continuations with their bifurcation tables and figures."""
        out = []
        if self.orbit_cases:
            out += self.case_files("orbits", self.orbit_cases) + self.case_files("orbit_paths", self.orbit_cases)
            out += ["results/tables/orbits.parquet", "results/tables/orbits.md"]
            out += [f"results/figures/{sid}_orbit_deflection.png" for sid in self.orbit_studies]
        for sid, name, _ in self.continuations():
            out += list(self.continuation_files(sid, name).values())
        return out

    def all_targets(self) -> list:
        return self.study_targets() + self.maps_targets() + self.verification_targets() + self.fidelity_targets()

    # -- tables and figures ------------------------------------------------------------------------

    def table_files(self, sid: str) -> dict:
        """``{table: {input key: file or [files]}}`` of the configured tables of a study (their kinds' inputs)."""
        out = {}
        for name, spec in self.studies[sid]["tables"].items():
            cases = spec.get("cases", list(self.studies[sid]["cases"]))
            files = {
                "modal": lambda: f"results/{sid}/modal_constants.parquet",
                "trials": lambda: f"results/{sid}/taguchi/{spec['case']}.parquet",
                "levels": lambda: f"results/{sid}/taguchi_levels/{spec['case']}.parquet",
                "gains": lambda: [f"results/{sid}/gains/{c}.parquet" for c in cases],
                "floquet": lambda: [f"results/{sid}/floquet/{c}.parquet" for c in cases],
            }
            out[name] = {key: files[key]() for key in TABLE_KINDS[spec["kind"]].inputs}
        return out

    def table_inputs(self, sid: str) -> list:
        """Every stage file any configured table of the study reads, once."""
        flat = []
        for keys in self.table_files(sid).values():
            for f in keys.values():
                flat += f if isinstance(f, list) else [f]
        return list(dict.fromkeys(flat))

    def table_params(self, sid: str) -> dict:
        """``{table: {study, spec, cases, rho_d, reference, files}}`` for the tables job of a study."""
        st = self.studies[sid]
        files = self.table_files(sid)
        out = {}
        for name, spec in st["tables"].items():
            rho_d = self.case_settings(sid, spec["case"])["rho_d"] if "case" in spec else None
            out[name] = {"study": sid, "spec": spec, "cases": spec.get("cases", list(st["cases"])), "rho_d": rho_d,
                         "reference": st.get("reference"), "files": files[name]}
        return out

    def figure_files(self, sid: str) -> dict:
        """``{figure: {stage: [file per case]}}`` of the configured figures of a study (their kinds' stages)."""
        return {
            name: {s: [f"results/{sid}/{s}/{c}.parquet" for c in spec["cases"]] for s in figure_kind(spec["kind"]).inputs}
            for name, spec in self.studies[sid]["figures"].items()
        }

    def figure_inputs(self, sid: str) -> list:
        """Every stage file any configured figure of the study reads, once."""
        return list(dict.fromkeys(f for stages in self.figure_files(sid).values()
                                  for files in stages.values() for f in files))

    def map_figure_outputs(self, sid: str) -> list:
        """The figures of a study's stability maps and Omega sweep, in drawing order."""
        out = []
        if sid in self.map_studies:
            out += [f"results/{sid}/figures/stability_{cid}.png" for cid in self.studies[sid]["cases"]]
        if sid in self.sweep_studies:
            out.append(f"results/{sid}/figures/omega_sweep.png")
        return out

    def map_figure_inputs(self, sid: str) -> dict:
        out = {}
        if sid in self.map_studies:
            pairs = self.cases_of([sid])
            out.update(map=self.case_files("stability", pairs), gains=self.case_files("gains", pairs),
                       levels=self.case_files("taguchi_levels", pairs))
        if sid in self.sweep_studies:
            out["sweep"] = f"results/{sid}/omega_sweep.parquet"
        return out

    def map_figure_params(self, sid: str) -> dict:
        cases = list(self.studies[sid]["cases"])
        return {
            "study": sid,
            "labels": arm_labels(self.arms[sid]),
            "cases": {c: self.case_settings(sid, c) for c in cases},
            "paper_gains": {c: self.paper_gains(sid, c) for c in cases},
            "stability_map": self.studies[sid].get("stability_map"),
            "omega_sweep": "omega_sweep" in self.studies[sid],
        }

    # -- designs (gain schedules, robustness, fastest decay) ---------------------------------------

    def design_cases(self, sid: str) -> dict:
        """``{case: {omega, rho_d, paper}}`` of a study."""
        out = {}
        for c in self.studies[sid]["cases"]:
            settings = self.case_settings(sid, c)
            out[c] = {"omega": settings["omega"], "rho_d": settings["rho_d"], "paper": self.paper_gains(sid, c)}
        return out

    def robust_cases(self, sid: str) -> list:
        return [c for c in self.studies[sid]["cases"] if self.case_settings(sid, c)["robustness"]]

    def design_figures(self) -> list:
        return [
            *[f"results/{s}/figures/schedule.png" for s in self.schedule_studies],
            *[f"results/{s}/figures/robustness.png" for s in self.robust_studies],
            *[f"results/{s}/figures/fastest_decay.png" for s in self.fastest_studies],
        ]

    def design_tables(self) -> list:
        exts = ("parquet", "md", "html")
        return [
            *[f"results/tables/robustness.{e}" for e in exts if self.robust_studies],
            *[f"results/tables/robustness_limits.{e}" for e in exts if self.robust_studies],
            *[f"results/tables/fastest_decay.{e}" for e in exts if self.fastest_studies],
        ]

    def design_targets(self) -> list:
        st = self.studies
        return [
            *[f"results/{s}/schedule.parquet" for s in self.schedule_studies],
            *[f"results/{s}/rule_designs.parquet" for s in self.schedule_studies if st[s]["schedule"].get("rule")],
            *[f"results/{s}/robustness/{c}.parquet" for s in self.robust_studies for c in self.robust_cases(s)],
            *[f"results/{s}/fastest_decay.parquet" for s in self.fastest_studies],
            *self.design_figures(),
            *self.design_tables(),
        ]

    def schedule(self, sid: str) -> dict:
        return resolve_schedule(self.studies[sid])
