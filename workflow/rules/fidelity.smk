# Model fidelity of the single-link arm: the paper's model vs + geometric stiffness ("gs") vs
# N = 4 + geometric stiffness + tip foreshortening ("best"), and the mode-count convergence
# N = 1..4 with the designed N = 1 gains.  Every study whose arm is a single_link model takes
# part unless its config says `fidelity: {enabled: false}`.
#
# Optional high-fidelity reference (Exudyn ANCF cable model, `pip install exudyn`):
#   snakemake -j2 hifi
# builds results/{study}/hifi/{case}.parquet and results/tables/fidelity.parquet against it.
# Without it (the default run) results/tables/fidelity.parquet compares the model levels with
# "best" (column `reference`); once the hifi files exist, the default run compares with them.

FIDELITY_STUDIES = [
    sid
    for sid, st in STUDIES.items()
    if ARMS[sid].kind == "single_link" and (st.get("fidelity") or {}).get("enabled", True)
]
HIFI_FILES = [f"results/{sid}/hifi/{cid}.parquet" for sid in FIDELITY_STUDIES for cid in STUDIES[sid]["cases"]]
# the high-fidelity files are inputs of the fidelity table when the target `hifi` is requested
# (known only when the DAG is built, hence the lambda) or when they all exist already
hifi_inputs = lambda w: (
    HIFI_FILES
    if "hifi" in (getattr(workflow.dag_settings, "targets", None) or ()) or all(os.path.exists(f) for f in HIFI_FILES)
    else []
)

fidelity_targets = lambda: (
    [f"results/{sid}/fidelity/{cid}.parquet" for sid in FIDELITY_STUDIES for cid in STUDIES[sid]["cases"]]
    + (["results/tables/fidelity.parquet", "results/tables/fidelity.md", "results/tables/mode_convergence.parquet",
        "results/tables/mode_convergence.md", "results/figures/mode_convergence.png"] if FIDELITY_STUDIES else [])
)


ruleorder: fidelity_table > table
ruleorder: mode_convergence_table > table
ruleorder: mode_convergence_table > figure


rule fidelity:
    input:
        arm=lambda w: arm_file(w.study),
        gains="results/{study}/gains/{case}.parquet",
    output:
        "results/{study}/fidelity/{case}.parquet",
    params:
        case=lambda w: case_settings(w.study, w.case),
    log:
        "logs/{study}/fidelity/{case}.log",
    conda:
        "../envs/flexstudy.yaml"
    script:
        "../scripts/fidelity.py"


rule mode_convergence:
    input:
        arm=lambda w: arm_file(w.study),
        gains="results/{study}/gains/{case}.parquet",
    output:
        "results/{study}/mode_convergence/{case}.parquet",
    params:
        case=lambda w: case_settings(w.study, w.case),
        modes=lambda w: (STUDIES[w.study].get("fidelity") or {}).get("modes", [1, 2, 3, 4]),
    log:
        "logs/{study}/mode_convergence/{case}.log",
    conda:
        "../envs/flexstudy.yaml"
    script:
        "../scripts/mode_convergence.py"


rule mode_convergence_table:
    input:
        [f"results/{sid}/mode_convergence/{cid}.parquet" for sid in FIDELITY_STUDIES for cid in STUDIES[sid]["cases"]],
    output:
        parquet="results/tables/mode_convergence.parquet",
        markdown=report(
            "results/tables/mode_convergence.md",
            caption="../report/mode_convergence.rst",
            category="Beyond the papers",
            subcategory="Mode convergence",
        ),
        figure=report("results/figures/mode_convergence.png", caption="../report/mode_convergence.rst", category="Beyond the papers",
                      subcategory="fidelity"),
    log:
        "logs/tables/mode_convergence.log",
    conda:
        "../envs/flexstudy.yaml"
    script:
        "../scripts/mode_convergence_table.py"


rule fidelity_table:
    input:
        fidelity=[f"results/{sid}/fidelity/{cid}.parquet" for sid in FIDELITY_STUDIES for cid in STUDIES[sid]["cases"]],
        hifi=hifi_inputs,
    output:
        parquet="results/tables/fidelity.parquet",
        markdown=report(
            "results/tables/fidelity.md",
            caption="../report/fidelity.rst",
            category="Beyond the papers",
            subcategory="Model fidelity",
        ),
    log:
        "logs/tables/fidelity.log",
    conda:
        "../envs/flexstudy.yaml"
    script:
        "../scripts/fidelity_table.py"


rule hifi_case:
    input:
        arm=lambda w: arm_file(w.study),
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
        HIFI_FILES,
        "results/tables/fidelity.parquet",
        "results/tables/fidelity.md",
