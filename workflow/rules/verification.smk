# Verification of the linearization: the nonlinear equations of motion under the same closed-loop
# law, settled on their periodic orbit, against the linear periodic response and its inverse dynamics.
# Cases: VERIFICATION_CASES in common.smk (a study's optional `nonlinear: {enabled, max_periods, rtol, atol}`).


# One job per study settles the nonlinear loops of all its cases; one Parquet file per case.
for _sid in VERIFICATION_STUDIES:

    rule:
        name:
            f"nonlinear_{_sid}"
        input:
            arm=arm_file(_sid),
            gains=case_files("gains", cases_of([_sid])),
            periodic=case_files("periodic", cases_of([_sid])),
        output:
            case_files("nonlinear", cases_of([_sid])),
        params:
            cases=[case_settings(_sid, c) for c in STUDIES[_sid]["cases"]],
            nonlinear=STUDIES[_sid].get("nonlinear") or {},
        priority: 10  # long: start before the light jobs
        log:
            f"logs/{_sid}/nonlinear.log",
        resources:
            runtime=60,
        conda:
            "../envs/flexstudy.yaml"
        script:
            "../scripts/nonlinear.py"


rule verification:
    input:
        arms=[arm_file(sid) for sid in VERIFICATION_STUDIES],
        periodic=case_files("periodic", VERIFICATION_CASES),
        inverse=case_files("inverse", VERIFICATION_CASES),
        nonlinear=case_files("nonlinear", VERIFICATION_CASES),
    output:
        parquet="results/tables/verification.parquet",
        markdown="results/tables/verification.md",
        html=report(
            "results/tables/verification.html",
            caption="../report/verification.rst",
            category="Beyond the papers",
            subcategory="Nonlinear check",
            labels={"analysis": "nonlinear check", "study": ", ".join(VERIFICATION_STUDIES),
                    "case": ", ".join(f"{sid}/{cid}" for sid, cid in VERIFICATION_CASES), "output": "table",
                    "file": "verification.html"},
        ),
    params:
        studies=VERIFICATION_STUDIES,
        labels={s: arm_labels(ARMS[s]) for s in VERIFICATION_STUDIES},
        cases=[[sid, cid] for sid, cid in VERIFICATION_CASES],
    log:
        "logs/tables/verification.log",
    conda:
        "../envs/flexstudy.yaml"
    script:
        "../scripts/verification.py"
