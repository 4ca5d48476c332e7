# The closed loop's own periodic orbit (flexstudy.response.orbits): per design case, Newton shooting with
# the variational equations and the orbit's multipliers beside the linearization's |rho|max; the table
# "linearized vs orbit"; a deflection figure per study.  A study's `continuations` run as their own jobs
# (flexstudy.response.continuation).  Targets: orbit_targets() (flexstudy.plan.Plan.orbit_targets).

orbit_targets = PLAN.orbit_targets


for _sid in PLAN.orbit_studies:
    _cases = [cid for _, cid in cases_of([_sid])]

    # one job per study: a default-run orbit costs 0.1-2 s, less than a job's start (imports, kernel load); the chain
    # orbits of config/chains.yaml take up to minutes (docs/chains.md)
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
for _sid in PLAN.figure_studies_of_orbits():
    _conts = PLAN.continuation_figures(_sid)

    rule:
        name:
            f"orbit_figures_{_sid}"
        input:
            paths=case_files("orbit_paths", cases_of([_sid])) if _sid in PLAN.orbit_studies else [],
            table="results/tables/orbits.parquet" if _sid in PLAN.orbit_studies else [],
            branches=[c["branch"] for c in _conts],
            bifurcations=[c["bifurcations"] for c in _conts],
        output:
            **{key: report(f, caption="../report/orbits.rst", category="Beyond the papers",
                           subcategory="Periodic orbits", labels=labels)
               for key, (f, labels) in PLAN.orbit_figures(_sid).items()},
        params:
            study=_sid,
            continuations=_conts,
        log:
            f"logs/{_sid}/orbit_figures.log",
        conda:
            "../envs/flexstudy.yaml"
        script:
            "../scripts/orbit_figures.py"
