# Verification of the linearization: the nonlinear equations of motion under the same closed-loop
# law, settled on their periodic orbit, against the linear periodic response and its inverse dynamics.
# A study's `nonlinear: {enabled, max_periods, rtol, atol}` is optional; absent means enabled with
# the defaults of flexstudy.nonlinear.NONLINEAR_DEFAULTS (60 periods, rtol 1e-10, atol 1e-12).
# (Helpers are lambdas and module-level lists: `snakemake --lint` rejects plain functions next to rules.)
from flexstudy.nonlinear import nonlinear_settings

VERIFICATION_CASES = [
    (sid, cid)
    for sid, st in STUDIES.items()
    if nonlinear_settings(st)["enabled"]
    for cid in st["cases"]
]
VERIFICATION_STUDIES = list(dict.fromkeys(sid for sid, _ in VERIFICATION_CASES))

verification_targets = lambda: (  # noqa: E731  (called by rule all)
    ["results/tables/verification.parquet", "results/tables/verification.md"] if VERIFICATION_CASES else []
)


ruleorder: verification > table


rule nonlinear:
    input:
        arm=lambda w: arm_file(w.study),
        gains="results/{study}/gains/{case}.parquet",
        periodic="results/{study}/periodic/{case}.parquet",
    output:
        "results/{study}/nonlinear/{case}.parquet",
    params:
        case=lambda w: case_settings(w.study, w.case),
        nonlinear=lambda w: nonlinear_settings(STUDIES[w.study]),
    log:
        "logs/{study}/nonlinear/{case}.log",
    resources:
        runtime=20,
    conda:
        "../envs/flexstudy.yaml"
    script:
        "../scripts/nonlinear.py"


rule verification:
    input:
        arms=[arm_file(sid) for sid in VERIFICATION_STUDIES],
        periodic=[f"results/{sid}/periodic/{cid}.parquet" for sid, cid in VERIFICATION_CASES],
        inverse=[f"results/{sid}/inverse/{cid}.parquet" for sid, cid in VERIFICATION_CASES],
        nonlinear=[f"results/{sid}/nonlinear/{cid}.parquet" for sid, cid in VERIFICATION_CASES],
    output:
        parquet="results/tables/verification.parquet",
        markdown=report(
            "results/tables/verification.md",
            caption="../report/verification.rst",
            category="Beyond the papers",
            subcategory="Nonlinear check",
        ),
    params:
        studies=VERIFICATION_STUDIES,
        cases=[[sid, cid] for sid, cid in VERIFICATION_CASES],
    log:
        "logs/tables/verification.log",
    conda:
        "../envs/flexstudy.yaml"
    script:
        "../scripts/verification.py"
