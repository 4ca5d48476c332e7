# The closed loop's own periodic orbit (flexstudy.response.orbits): per design case, Newton shooting with
# the variational equations and the orbit's multipliers beside the linearization's |rho|max; the table
# "linearized vs orbit"; a deflection figure per study.  A study's `continuations` run as their own jobs
# (flexstudy.response.continuation).  Targets: orbit_targets() (flexstudy.plan.Plan.orbit_targets).

orbit_targets = PLAN.orbit_targets


for _sid in PLAN.orbit_studies:
    _cases = [cid for _, cid in cases_of([_sid])]

    # one job per study: an orbit costs 0.1-2 s, less than a job's start (imports, kernel load)
    rule:
        name:
            f"orbits_{_sid}"
        input:
            arm=arm_file(_sid),
            gains=[f"results/{_sid}/gains/{cid}.parquet" for cid in _cases],
            periodic=[f"results/{_sid}/periodic/{cid}.parquet" for cid in _cases],
        output:
            orbits=[f"results/{_sid}/orbits/{cid}.parquet" for cid in _cases],
            paths=[f"results/{_sid}/orbit_paths/{cid}.parquet" for cid in _cases],
        params:
            study=_sid,
            cases=[case_settings(_sid, cid) for cid in _cases],
            orbits=STUDIES[_sid].get("orbits") or {},
        log:
            f"logs/{_sid}/orbits.log",
        conda:
            "../envs/flexstudy.yaml"
        script:
            "../scripts/orbit.py"


rule orbit_table:
    input:
        orbits=case_files("orbits", PLAN.orbit_cases),
    output:
        parquet="results/tables/orbits.parquet",
        markdown="results/tables/orbits.md",
        html=report(
            "results/tables/orbits.html",
            caption="../report/orbits.rst",
            category="Beyond the papers",
            subcategory="Periodic orbits",
            labels={"analysis": "orbit vs linearization", "study": ", ".join(PLAN.orbit_studies), "output": "table",
                    "file": "orbits.html"},
        ),
    params:
        labels={s: arm_labels(ARMS[s]) for s in PLAN.orbit_studies},
    log:
        "logs/tables/orbits.log",
    conda:
        "../envs/flexstudy.yaml"
    script:
        "../scripts/orbit_table.py"


for _sid, _name, _spec in PLAN.continuations():
    _files = PLAN.continuation_files(_sid, _name)

    rule:
        name:
            f"continuation_{_sid}_{_name}"
        input:
            arm=arm_file(_sid),
            gains=[] if "gains" in _spec else f"results/{_sid}/gains/{_spec['case']}.parquet",
        output:
            branch=_files["branch"],
            bifurcations=_files["bifurcations"],
        params:
            name=_name,
            spec=_spec,
            omega_over_pi=PLAN.continuation_start(_sid, _spec),
            orbits=STUDIES[_sid].get("orbits") or {},
            source=f"{_SOURCES}: studies.{_sid}.continuations.{_name}",
        priority: 10  # long: start before the light jobs
        log:
            f"logs/{_sid}/continuation_{_name}.log",
        conda:
            "../envs/flexstudy.yaml"
        script:
            "../scripts/continuation.py"


# one figure job per study: the orbits' deflection figure and the figure of every continuation of the study
def _orbit_figure_outputs(sid):
    out = {}
    if sid in PLAN.orbit_studies:
        out["deflection"] = report(
            f"results/figures/{sid}_orbit_deflection.png", caption="../report/orbits.rst",
            category="Beyond the papers", subcategory="Periodic orbits",
            labels={"analysis": "orbit deflection", "study": sid, "output": "figure",
                    "file": f"{sid}_orbit_deflection.png"})
    for s_, name, _ in PLAN.continuations():
        if s_ == sid:
            out[f"continuation_{name}"] = report(
                PLAN.continuation_files(sid, name)["figure"], caption="../report/orbits.rst",
                category="Beyond the papers", subcategory="Periodic orbits",
                labels={"analysis": f"continuation {name}", "study": sid, "output": "figure",
                        "file": f"{sid}_continuation_{name}.png"})
    return out


def _continuation_figure_params(sid):
    return [{"name": name, "branch": PLAN.continuation_files(sid, name)["branch"],
             "bifurcations": PLAN.continuation_files(sid, name)["bifurcations"],
             "title": f"{sid}, {name}: |μ|max of the orbit and linearized |ρ|max along {spec['parameter']}",
             "label": "Ω/π" if spec["parameter"] == "omega_over_pi" else spec["parameter"]}
            for s_, name, spec in PLAN.continuations() if s_ == sid]


for _sid in sorted(set(PLAN.orbit_studies) | {s_ for s_, _, _ in PLAN.continuations()}):
    _conts = _continuation_figure_params(_sid)

    rule:
        name:
            f"orbit_figures_{_sid}"
        input:
            paths=case_files("orbit_paths", cases_of([_sid])) if _sid in PLAN.orbit_studies else [],
            table="results/tables/orbits.parquet" if _sid in PLAN.orbit_studies else [],
            branches=[c["branch"] for c in _conts],
            bifurcations=[c["bifurcations"] for c in _conts],
        output:
            **_orbit_figure_outputs(_sid),
        params:
            study=_sid,
            continuations=_conts,
        log:
            f"logs/{_sid}/orbit_figures.log",
        conda:
            "../envs/flexstudy.yaml"
        script:
            "../scripts/orbit_figures.py"
