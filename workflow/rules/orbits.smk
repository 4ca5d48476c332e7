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


for _sid in PLAN.orbit_studies:

    rule:
        name:
            f"orbit_figure_{_sid}"
        input:
            paths=case_files("orbit_paths", cases_of([_sid])),
            table="results/tables/orbits.parquet",
        output:
            report(
                f"results/figures/{_sid}_orbit_deflection.png",
                caption="../report/orbits.rst",
                category="Beyond the papers",
                subcategory="Periodic orbits",
                labels={"analysis": "orbit deflection", "study": _sid, "output": "figure",
                        "file": f"{_sid}_orbit_deflection.png"},
            ),
        params:
            study=_sid,
        log:
            f"logs/{_sid}/orbit_figure.log",
        conda:
            "../envs/flexstudy.yaml"
        script:
            "../scripts/orbit_figure.py"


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

    rule:
        name:
            f"continuation_figure_{_sid}_{_name}"
        input:
            branch=_files["branch"],
            bifurcations=_files["bifurcations"],
        output:
            report(
                _files["figure"],
                caption="../report/orbits.rst",
                category="Beyond the papers",
                subcategory="Periodic orbits",
                labels={"analysis": f"continuation {_name}", "study": _sid, "output": "figure",
                        "file": f"{_sid}_continuation_{_name}.png"},
            ),
        params:
            title=f"{_sid}, {_name}: |μ|max of the orbit and linearized |ρ|max along {_spec['parameter']}",
            label="Ω/π" if _spec["parameter"] == "omega_over_pi" else _spec["parameter"],
        log:
            f"logs/{_sid}/continuation_figure_{_name}.log",
        conda:
            "../envs/flexstudy.yaml"
        script:
            "../scripts/continuation_figure.py"
