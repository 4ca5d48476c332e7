# Designs an engineer can deploy: gains scheduled over Omega, robustness to parameter
# uncertainty, the fastest decay each Omega allows.  Coarse jobs: one per study and analysis, and one
# job drawing every design figure and writing the three aggregate tables (it reads tables only).
# The lists and per-case settings come from PLAN (flexstudy.plan); only lambdas here (plain functions
# beside rules trigger the linter's "Mixed rules and functions").

_design_cases = PLAN.design_cases  # case -> omega, target, paper gains of a study
_robust_cases = PLAN.robust_cases
_robust_studies = PLAN.robust_studies
_design_figures = PLAN.design_figures()
_design_tables = PLAN.design_tables()
_study_names = lambda: "(?:" + "|".join(sorted(STUDIES)) + ")"  # noqa: E731  (results/tables/ is not a study)
_design_caption = lambda f: f"../report/design_{os.path.basename(f)[:-4]}.rst"  # noqa: E731
_design_analysis = {"schedule": "gain schedule", "robustness": "robustness", "robustness_limits": "robustness limits",
                    "fastest_decay": "fastest decay"}
_design_labels = lambda f: {  # noqa: E731  (report labels of a design figure or table)
    "analysis": _design_analysis[os.path.basename(f).rsplit(".", 1)[0]],
    "study": (", ".join(PLAN.fastest_studies if "fastest" in f else _robust_studies)
              if f.startswith("results/tables/") else f.split("/")[1]),
    "output": "table" if f.endswith(".html") else "figure",
    "file": os.path.relpath(f, "results"),
}


rule schedule:
    wildcard_constraints:
        study=_study_names(),
    input:
        arm=lambda w: arm_file(w.study),
        gains=lambda w: [f"results/{w.study}/gains/{c}.parquet" for c in STUDIES[w.study]["cases"]],
    output:
        "results/{study}/schedule.parquet",
    params:
        schedule=lambda w: PLAN.schedule(w.study),
        cases=lambda w: list(STUDIES[w.study]["cases"]),
    log:
        "logs/{study}/schedule.log",
    priority: 5  # the design report waits for the schedules, robustness and fastest decay
    resources:
        runtime=20,
    conda:
        "../envs/flexstudy.yaml"
    script:
        "../scripts/schedule.py"


rule rule_designs:
    wildcard_constraints:
        study=_study_names(),
    input:
        arm=lambda w: arm_file(w.study),
        gains=lambda w: [f"results/{w.study}/gains/{c}.parquet" for c in STUDIES[w.study]["cases"]],
    output:
        "results/{study}/rule_designs.parquet",
    params:
        schedule=lambda w: PLAN.schedule(w.study),
        cases=lambda w: list(STUDIES[w.study]["cases"]),
        paper=lambda w: {c: paper_gains(w.study, c) for c in STUDIES[w.study]["cases"]},
    log:
        "logs/{study}/rule_designs.log",
    conda:
        "../envs/flexstudy.yaml"
    script:
        "../scripts/rule_designs.py"


rule fastest_decay:
    wildcard_constraints:
        study=_study_names(),
    input:
        arm=lambda w: arm_file(w.study),
        gains=lambda w: [f"results/{w.study}/gains/{c}.parquet" for c in STUDIES[w.study]["cases"]],
        levels=lambda w: [f"results/{w.study}/taguchi_levels/{c}.parquet" for c in STUDIES[w.study]["cases"]],
    output:
        "results/{study}/fastest_decay.parquet",
    params:
        spec=lambda w: STUDIES[w.study]["fastest_decay"],
        cases=lambda w: _design_cases(w.study),
    log:
        "logs/{study}/fastest_decay.log",
    priority: 5
    resources:
        runtime=20,
    conda:
        "../envs/flexstudy.yaml"
    script:
        "../scripts/fastest_decay.py"


# one robustness job per study (its outputs are the configured cases, so the rule is made per study)
for _sid in _robust_studies:

    rule:
        name:
            f"robustness_{_sid}"
        input:
            arm=arm_file(_sid),
            gains=[f"results/{_sid}/gains/{c}.parquet" for c in _robust_cases(_sid)],
        output:
            samples=[f"results/{_sid}/robustness/{c}.parquet" for c in _robust_cases(_sid)],
            summary=f"results/{_sid}/robustness_summary.parquet",
            sweep=f"results/{_sid}/robustness_sweep.parquet",
            limits=f"results/{_sid}/robustness_limits.parquet",
        params:
            study=_sid,
            cases={c: {**_design_cases(_sid)[c], "robustness": case_settings(_sid, c)["robustness"],
                       "tolerance": case_settings(_sid, c)["tolerance"]} for c in _robust_cases(_sid)},
        log:
            f"logs/{_sid}/robustness.log",
        priority: 5
        resources:
            runtime=20,
        conda:
            "../envs/flexstudy.yaml"
        script:
            "../scripts/robustness.py"


rule design_report:
    input:
        gains=[f"results/{s}/gains/{c}.parquet" for s in STUDIES for c in STUDIES[s]["cases"]],
        schedule=[f"results/{s}/schedule.parquet" for s in PLAN.schedule_studies],
        robustness=[f"results/{s}/robustness/{c}.parquet" for s in _robust_studies for c in _robust_cases(s)],
        summary=[f"results/{s}/robustness_summary.parquet" for s in _robust_studies],
        sweep=[f"results/{s}/robustness_sweep.parquet" for s in _robust_studies],
        limits=[f"results/{s}/robustness_limits.parquet" for s in _robust_studies],
        fastest=[f"results/{s}/fastest_decay.parquet" for s in PLAN.fastest_studies],
    output:
        figures=[
            report(f, caption=_design_caption(f), category="Beyond the papers", subcategory="Deployable designs",
                   labels=_design_labels(f))
            for f in _design_figures
        ],
        tables=[
            report(f, caption="../report/design_table.rst", category="Beyond the papers",
                   subcategory="Deployable designs", labels=_design_labels(f)) if f.endswith(".html") else f
            for f in _design_tables
        ],
    params:
        studies={s: {"gain_units": arm_labels(ARMS[s])["gain_units"], "gain_names": list(ARMS[s].gain_names),
                     "cases": _design_cases(s),
                     "schedule": PLAN.schedule(s), "reference": STUDIES[s].get("reference"),
                     "robust_cases": _robust_cases(s),
                     "parameter_units": parameter_units(ARMS[s].kind)} for s in STUDIES},
    log:
        "logs/design_report.log",
    conda:
        "../envs/flexstudy.yaml"
    script:
        "../scripts/design_report.py"
