# Where in the gain plane is the arm stable?  |rho|max over a grid of two gains per case
# (studies with a `stability_map` block) and versus Omega (studies with an `omega_sweep` block).
# Targets: maps_targets() in common.smk.


# One job per study computes the maps of all its cases (one process: the engine and its compiled
# kernels are loaded once); one Parquet file per case.
for _sid in MAP_STUDIES:

    rule:
        name:
            f"stability_maps_{_sid}"
        input:
            arm=arm_file(_sid),
            gains=case_files("gains", cases_of([_sid])),
            levels=case_files("taguchi_levels", cases_of([_sid])),
        output:
            case_files("stability", cases_of([_sid])),
        params:
            cases=[case_settings(_sid, c) for c in STUDIES[_sid]["cases"]],
            spec=STUDIES[_sid]["stability_map"],
            paper_gains=[paper_gains(_sid, c) for c in STUDIES[_sid]["cases"]],
        priority: 20  # the longest jobs after the designs
        log:
            f"logs/{_sid}/stability.log",
        resources:
            runtime=60,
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
    priority: 20  # the longest jobs after the designs
    log:
        "logs/{study}/omega_sweep.log",
    resources:
        runtime=20,
    conda:
        "../envs/flexstudy.yaml"
    script:
        "../scripts/omega_sweep.py"


# One figure job per study draws its stability maps and its Omega sweep (after all of them exist).
for _sid in [s for s in STUDIES if map_figure_outputs(s)]:

    rule:
        name:
            f"map_figures_{_sid}"
        input:
            **map_figure_inputs(_sid),
        output:
            [
                report(
                    f,
                    caption="../report/omega_sweep.rst" if f.endswith("omega_sweep.png") else "../report/stability.rst",
                    category="Beyond the papers",
                    subcategory="Omega sweeps" if f.endswith("omega_sweep.png") else "Stability maps",
                    labels={
                        # the study's position in the config, then the case's in the natural order (2pi before 10pi)
                        ORDER_LABEL: f"{list(STUDIES).index(_sid) + 1}."
                        + order_labels(STUDIES[_sid]["cases"]).get(os.path.basename(f)[len("stability_"):-4], "00"),
                        "analysis": "omega sweep" if f.endswith("omega_sweep.png") else "stability map",
                        "study": _sid,
                        "case": "" if f.endswith("omega_sweep.png") else os.path.basename(f)[len("stability_"):-4],
                        "output": "figure",
                        "file": os.path.relpath(f, "results"),
                    },
                )
                for f in map_figure_outputs(_sid)
            ],
        params:
            figure=map_figure_params(_sid),
        log:
            f"logs/{_sid}/figures/maps.log",
        conda:
            "../envs/flexstudy.yaml"
        script:
            "../scripts/map_figures.py"
