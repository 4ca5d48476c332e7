# Where in the gain plane is the arm stable?  |rho|max over a grid of two gains per case
# (studies with a `stability_map` block) and versus Omega (studies with an `omega_sweep` block).
# Only lambdas here: plain functions beside rules trigger the linter's "Mixed rules and functions".

maps_targets = lambda: [  # noqa: E731
    *[
        f"results/{sid}/stability/{cid}.parquet"
        for sid, st in STUDIES.items()
        if "stability_map" in st
        for cid in st["cases"]
    ],
    *[
        f"results/figures/{sid}_stability_{cid}.png"
        for sid, st in STUDIES.items()
        if "stability_map" in st
        for cid in st["cases"]
    ],
    *[f"results/{sid}/omega_sweep.parquet" for sid, st in STUDIES.items() if "omega_sweep" in st],
    *[f"results/figures/{sid}_omega_sweep.png" for sid, st in STUDIES.items() if "omega_sweep" in st],
]


# rule `figure` writes results/figures/{figure}.png too; its wildcard is restricted to the configured
# figure names (common.smk), and these rule orders keep the outputs unambiguous should that change
ruleorder: stability_figure > figure
ruleorder: omega_sweep_figure > figure


rule stability_map:
    input:
        arm=lambda w: arm_file(w.study),
        gains="results/{study}/gains/{case}.parquet",
        levels="results/{study}/taguchi_levels/{case}.parquet",
    output:
        "results/{study}/stability/{case}.parquet",
    params:
        case=lambda w: case_settings(w.study, w.case),
        spec=lambda w: STUDIES[w.study]["stability_map"],
        paper_gains=lambda w: paper_gains(w.study, w.case),
    log:
        "logs/{study}/stability/{case}.log",
    resources:
        runtime=20,
    conda:
        "../envs/flexstudy.yaml"
    script:
        "../scripts/stability_map.py"


rule omega_sweep:
    input:
        arm=lambda w: arm_file(w.study),
        gains=lambda w: [f"results/{w.study}/gains/{c}.parquet" for c in STUDIES[w.study]["cases"]],
    output:
        "results/{study}/omega_sweep.parquet",
    params:
        spec=lambda w: STUDIES[w.study]["omega_sweep"],
        cases=lambda w: list(STUDIES[w.study]["cases"]),
    log:
        "logs/{study}/omega_sweep.log",
    resources:
        runtime=20,
    conda:
        "../envs/flexstudy.yaml"
    script:
        "../scripts/omega_sweep.py"


rule stability_figure:
    input:
        map="results/{study}/stability/{case}.parquet",
        gains="results/{study}/gains/{case}.parquet",
        levels="results/{study}/taguchi_levels/{case}.parquet",
    output:
        report(
            "results/figures/{study}_stability_{case}.png",
            caption="../report/stability.rst",
            category="Beyond the papers",
            subcategory="Stability maps",
        ),
    params:
        figure=lambda w: {
            "kind_of_figure": "stability",
            "study": w.study,
            "kind": ARMS[w.study].kind,
            "case": case_settings(w.study, w.case),
            "spec": STUDIES[w.study]["stability_map"],
            "paper_gains": paper_gains(w.study, w.case),
        },
    log:
        "logs/figures/{study}_stability_{case}.log",
    conda:
        "../envs/flexstudy.yaml"
    script:
        "../scripts/map_figure.py"


rule omega_sweep_figure:
    input:
        sweep="results/{study}/omega_sweep.parquet",
    output:
        report(
            "results/figures/{study}_omega_sweep.png",
            caption="../report/omega_sweep.rst",
            category="Beyond the papers",
            subcategory="Omega sweeps",
        ),
    params:
        figure=lambda w: {
            "kind_of_figure": "omega_sweep",
            "study": w.study,
            "kind": ARMS[w.study].kind,
            "cases": list(STUDIES[w.study]["cases"]),
            "omegas": {c: case_settings(w.study, c)["omega"] for c in STUDIES[w.study]["cases"]},
            "rho_d": {c: case_settings(w.study, c)["rho_d"] for c in STUDIES[w.study]["cases"]},
        },
    log:
        "logs/figures/{study}_omega_sweep.log",
    conda:
        "../envs/flexstudy.yaml"
    script:
        "../scripts/map_figure.py"
