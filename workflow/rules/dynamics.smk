# Compute stages: modal constants -> Taguchi design -> Floquet multipliers -> periodic response
# -> tip motion and actuator forces (rule response), and the transient response where configured.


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


# One job per designed case for its closed loop: the Floquet multipliers (uncontrolled, designed and
# the paper's gains), the periodic response and, from it, the tip motion and actuator forces.  Three
# stages, three Parquet files; one process, so the engine and the tables are loaded once per case.
rule response:
    input:
        arm=lambda w: arm_file(w.study),
        gains="results/{study}/gains/{case}.parquet",
    output:
        floquet="results/{study}/floquet/{case}.parquet",
        periodic="results/{study}/periodic/{case}.parquet",
        inverse="results/{study}/inverse/{case}.parquet",
    params:
        case=lambda w: case_settings(w.study, w.case),
        paper_gains=lambda w: paper_gains(w.study, w.case),
    log:
        "logs/{study}/response/{case}.log",
    conda:
        "../envs/flexstudy.yaml"
    script:
        "../scripts/response.py"


rule transient:
    input:
        arm=lambda w: arm_file(w.study),
        gains="results/{study}/gains/{case}.parquet",
    output:
        "results/{study}/transient/{case}.parquet",
    params:
        case=lambda w: case_settings(w.study, w.case),
    log:
        "logs/{study}/transient/{case}.log",
    conda:
        "../envs/flexstudy.yaml"
    script:
        "../scripts/transient.py"
