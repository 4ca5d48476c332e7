# Model fidelity of the single-link arm: the paper's model vs + geometric stiffness ("gs") vs
# N = 4 + geometric stiffness + tip foreshortening ("best"), and the mode-count convergence
# N = 1..4 with the designed N = 1 gains.  Cases: FIDELITY_CASES in common.smk (every study whose
# arm is a single_link model unless its config says `fidelity: {enabled: false}`).
#
# results/tables/fidelity.* compares the model levels with "best" (default run).  The optional
# high-fidelity reference (Exudyn ANCF cable model, `pip install exudyn==1.13.6`):
#   snakemake -j2 hifi
# builds results/{study}/hifi/{case}.parquet and results/tables/fidelity_hifi.* against it.


# One job per study for each analysis (its cases in one process: the models and the engine are loaded
# once); one Parquet file per case.
for _sid in FIDELITY_STUDIES:

    rule:
        name:
            f"fidelity_{_sid}"
        input:
            arm=arm_file(_sid),
            gains=case_files("gains", cases_of([_sid])),
        output:
            case_files("fidelity", cases_of([_sid])),
        params:
            cases=[case_settings(_sid, c) for c in STUDIES[_sid]["cases"]],
        log:
            f"logs/{_sid}/fidelity.log",
        conda:
            "../envs/flexstudy.yaml"
        script:
            "../scripts/fidelity.py"

    rule:
        name:
            f"mode_convergence_{_sid}"
        input:
            arm=arm_file(_sid),
            gains=case_files("gains", cases_of([_sid])),
        output:
            case_files("mode_convergence", cases_of([_sid])),
        params:
            study=_sid,
            cases=[case_settings(_sid, c) for c in STUDIES[_sid]["cases"]],
            modes=(STUDIES[_sid].get("fidelity") or {}).get("modes", [1, 2, 3, 4]),
        log:
            f"logs/{_sid}/mode_convergence.log",
        conda:
            "../envs/flexstudy.yaml"
        script:
            "../scripts/mode_convergence.py"


rule mode_convergence_table:
    input:
        case_files("mode_convergence", FIDELITY_CASES),
    output:
        parquet="results/tables/mode_convergence.parquet",
        markdown="results/tables/mode_convergence.md",
        html=report(
            "results/tables/mode_convergence.html",
            caption="../report/mode_convergence.rst",
            category="Beyond the papers",
            subcategory="Mode convergence",
            labels={"analysis": "mode convergence", "study": ", ".join(FIDELITY_STUDIES),
                    "case": ", ".join(f"{sid}/{cid}" for sid, cid in FIDELITY_CASES), "output": "table",
                    "file": "mode_convergence.html"},
        ),
        figure=report(
            "results/figures/mode_convergence.png",
            caption="../report/mode_convergence.rst",
            category="Beyond the papers",
            subcategory="Mode convergence",
            labels={"analysis": "mode convergence", "study": ", ".join(FIDELITY_STUDIES),
                    "case": ", ".join(f"{sid}/{cid}" for sid, cid in FIDELITY_CASES), "output": "figure",
                    "file": "mode_convergence.png"},
        ),
    params:
        labels={s: arm_labels(ARMS[s]) for s in FIDELITY_STUDIES},
    log:
        "logs/tables/mode_convergence.log",
    conda:
        "../envs/flexstudy.yaml"
    script:
        "../scripts/mode_convergence_table.py"


rule fidelity_table:
    input:
        fidelity=case_files("fidelity", FIDELITY_CASES),
        hifi=[],
    output:
        parquet="results/tables/fidelity.parquet",
        markdown="results/tables/fidelity.md",
        html=report(
            "results/tables/fidelity.html",
            caption="../report/fidelity.rst",
            category="Beyond the papers",
            subcategory="Model fidelity",
            labels={"analysis": "model fidelity (reference: best model level)", "study": ", ".join(FIDELITY_STUDIES),
                    "case": ", ".join(f"{sid}/{cid}" for sid, cid in FIDELITY_CASES), "output": "table",
                    "file": "fidelity.html"},
        ),
    params:
        labels={s: arm_labels(ARMS[s]) for s in FIDELITY_STUDIES},
        cases=[list(pair) for pair in FIDELITY_CASES],
        reference="best",
    log:
        "logs/tables/fidelity.log",
    conda:
        "../envs/flexstudy.yaml"
    script:
        "../scripts/fidelity_table.py"


rule fidelity_hifi_table:
    input:
        fidelity=case_files("fidelity", FIDELITY_CASES),
        hifi=HIFI_FILES,
    output:
        parquet="results/tables/fidelity_hifi.parquet",
        markdown="results/tables/fidelity_hifi.md",
        html=report(
            "results/tables/fidelity_hifi.html",
            caption="../report/fidelity.rst",
            category="Beyond the papers",
            subcategory="Model fidelity",
            labels={"analysis": "model fidelity (reference: Exudyn high-fidelity model)", "study": ", ".join(FIDELITY_STUDIES),
                    "case": ", ".join(f"{sid}/{cid}" for sid, cid in FIDELITY_CASES), "output": "table",
                    "file": "fidelity_hifi.html"},
        ),
    params:
        labels={s: arm_labels(ARMS[s]) for s in FIDELITY_STUDIES},
        cases=[list(pair) for pair in FIDELITY_CASES],
        reference="hifi",
    log:
        "logs/tables/fidelity_hifi.log",
    conda:
        "../envs/flexstudy.yaml"
    script:
        "../scripts/fidelity_table.py"


rule hifi_case:
    input:
        arm=hifi_arm,
        gains="results/{study}/gains/{case}.parquet",
    output:
        "results/{study}/hifi/{case}.parquet",
    params:
        case=lambda w: case_settings(w.study, w.case),
        elements=16,
        steps_per_period=4000,
    log:
        "logs/{study}/hifi/{case}.log",
    resources:
        runtime=30,
    conda:
        "../envs/hifi.yaml"
    script:
        "../scripts/fidelity_hifi.py"


rule hifi:
    input:
        hifi_targets(),


# Mode-count convergence with the closed loop's boundary condition (hub free with its inertia, the
# joint PD on it), N = 1..6, the designed N = 1 gains fixed; FE beam reference.  Not in the default
# run (about 40 s on 2 cores):  snakemake -j2 closed_loop_modes
for _sid in CLOSED_LOOP_MODE_STUDIES:

    rule:
        name:
            f"closed_loop_modes_{_sid}"
        input:
            arm=STUDIES[_sid]["closed_loop_modes"].get("arm", arm_file(_sid)),
            gains=case_files("gains", cases_of([_sid])),
        output:
            f"results/{_sid}/closed_loop_modes.parquet",
        params:
            study=_sid,
            cases=[case_settings(_sid, c) for c in STUDIES[_sid]["cases"]],
            modes=STUDIES[_sid]["closed_loop_modes"].get("modes", [1, 2, 3, 4, 5, 6]),
            elements=STUDIES[_sid]["closed_loop_modes"].get("elements", 200),
        log:
            f"logs/{_sid}/closed_loop_modes.log",
        conda:
            "../envs/flexstudy.yaml"
        script:
            "../scripts/closed_loop_modes.py"


rule closed_loop_modes:
    input:
        [f"results/{sid}/closed_loop_modes.parquet" for sid in CLOSED_LOOP_MODE_STUDIES],
    output:
        parquet="results/tables/closed_loop_modes.parquet",
        markdown="results/tables/closed_loop_modes.md",
        figure="results/figures/closed_loop_modes.png",
    log:
        "logs/tables/closed_loop_modes.log",
    conda:
        "../envs/flexstudy.yaml"
    script:
        "../scripts/closed_loop_modes_table.py"
