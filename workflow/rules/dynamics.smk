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


rule taguchi:
    input:
        arm=lambda w: arm_file(w.study),
    output:
        trials="results/{study}/taguchi/{case}.parquet",
        levels="results/{study}/taguchi_levels/{case}.parquet",
        gains="results/{study}/gains/{case}.parquet",
    params:
        case=lambda w: case_settings(w.study, w.case),
    priority: 50  # every analysis of a case waits for its design: start these first
    log:
        "logs/{study}/taguchi/{case}.log",
    resources:
        runtime=30,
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
