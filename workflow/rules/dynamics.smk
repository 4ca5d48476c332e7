# Compute stages: modal constants -> Taguchi design -> Floquet multipliers -> periodic response
# -> tip motion and actuator forces, and the transient response where configured (rule response_<study>).


rule modal_constants:
    input:
        arm=lambda w: arm_file(w.study),
    output:
        "results/{study}/modal_constants.parquet",
    log:
        "logs/{study}/modal_constants.log",
    conda:
        "../envs/flexstudy.yaml"
    script:
        "../scripts/modal_constants.py"


# One job per study for the iterated Taguchi designs of its cases (each case on its own: a case's
# design depends on its Omega, target and levels only).  One process per study, because a design
# costs less than a process start with the engine (about 1.5 s); one log file per case.
for _sid in STUDIES:

    rule:
        name:
            f"taguchi_{_sid}"
        input:
            arm=arm_file(_sid),
        output:
            trials=case_files("taguchi", cases_of([_sid])),
            levels=case_files("taguchi_levels", cases_of([_sid])),
            gains=case_files("gains", cases_of([_sid])),
        params:
            cases=[case_settings(_sid, c) for c in STUDIES[_sid]["cases"]],
        priority: 50  # every analysis of a case waits for its design: start these first
        log:
            [f"logs/{_sid}/taguchi/{c}.log" for c in STUDIES[_sid]["cases"]],
        resources:
            runtime=30,
            mem_mb=4000,
        conda:
            "../envs/flexstudy.yaml"
        script:
            "../scripts/taguchi.py"


# One job per study for the closed loops of its designed cases: the Floquet multipliers (uncontrolled,
# designed and the paper's gains), the periodic response and, from it, the tip motion and actuator
# forces, and the transient response where a case configures one.  One Parquet file per stage and
# case; one process, so the engine and the tables are loaded once per study.
for _sid in STUDIES:

    rule:
        name:
            f"response_{_sid}"
        input:
            arm=arm_file(_sid),
            gains=case_files("gains", cases_of([_sid])),
        output:
            floquet=case_files("floquet", cases_of([_sid])),
            periodic=case_files("periodic", cases_of([_sid])),
            inverse=case_files("inverse", cases_of([_sid])),
            transient=case_files("transient", [(_sid, c) for c in STUDIES[_sid]["cases"] if has_transient(_sid, c)]),
        params:
            cases=[case_settings(_sid, c) for c in STUDIES[_sid]["cases"]],
            paper_gains=[paper_gains(_sid, c) for c in STUDIES[_sid]["cases"]],
        log:
            f"logs/{_sid}/response.log",
        conda:
            "../envs/flexstudy.yaml"
        script:
            "../scripts/response.py"
