# Design-space sweeps (docs/sweeps.md): one job per block of points (`sweep_block_<sweep>`), writing the
# hive-partitioned dataset results/sweeps/<sweep>/analysis=<analysis>/<block>.parquet; one job per sweep
# for its summary, readings and figures, and one for its Sobol' indices when configured.
# Rules are made per sweep (their outputs name the sweep's analyses); the blocks and their points come
# from the configuration only (flexstudy.sweeps.spec.sweep_blocks), never from which files exist.

_sweep_block_files = lambda n: [  # noqa: E731
    f"results/sweeps/{n}/analysis={a}/{b}.parquet" for b in SWEEP_BLOCKS[n] for a in SWEEPS[n].analyses
]
_sweep_figures = lambda n: [f"results/figures/sweeps/{n}/{f}.png" for f in sweep_figure_specs(n)]  # noqa: E731
_sweep_readings = lambda n: [  # noqa: E731
    f"results/sweep_tables/{n}/{r}.{e}" for r in SWEEPS[n].readings for e in ("parquet", "md")
]
sweep_targets = lambda: [  # noqa: E731
    f
    for n in SWEEPS
    for f in [
        *_sweep_block_files(n),
        f"results/sweep_tables/{n}/summary.parquet",
        f"results/sweep_tables/{n}/summary.md",
        f"results/sweep_tables/{n}/summary.html",
        *_sweep_readings(n),
        *_sweep_figures(n),
        *(
            [f"results/sweep_tables/{n}/sensitivity.parquet", f"results/sweep_tables/{n}/sensitivity.md",
             f"results/figures/sweeps/{n}/sensitivity.png"]
            if SWEEPS[n].sensitivity
            else []
        ),
    ]
]


for _n, _sw in SWEEPS.items():

    rule:
        name:
            f"sweep_block_{_n}"
        wildcard_constraints:
            block="[a-z0-9_-]+",
        input:
            arm=_sw.arm_path,
        output:
            [f"results/sweeps/{_n}/analysis={a}/{{block}}.parquet" for a in _sw.analyses],
        params:
            # the block's points and a hash of what determines their results (arm file, analyses, target,
            # efforts, engine): the rerun triggers.  The job reads the sweep from the config itself, so that
            # an edit elsewhere in the sweep (another axis value, the readings, the figures) reruns only the
            # blocks whose points change
            sweep=_n,
            points=lambda w, n=_n: SWEEP_BLOCKS[n][w.block],
            settings=SWEEP_SETTINGS[_n],
        log:
            f"logs/sweeps/{_n}/{{block}}.log",
        resources:
            runtime=30,
        # on a cluster, `group-components: [sweep_blocks=<k>]` (profiles/slurm) submits k blocks per cluster job
        group:
            "sweep_blocks"
        conda:
            "../envs/flexstudy.yaml"
        script:
            "../scripts/sweep_block.py"

    rule:
        name:
            f"sweep_summary_{_n}"
        input:
            blocks=_sweep_block_files(_n),
        output:
            table=f"results/sweep_tables/{_n}/summary.parquet",
            markdown=f"results/sweep_tables/{_n}/summary.md",
            html=report(f"results/sweep_tables/{_n}/summary.html", caption="../report/sweep_summary.rst",
                        category="Design-space sweeps", subcategory=_n,
                        labels={"sweep": _n, "figure": "summary table", "file": f"sweep_tables/{_n}/summary.html"}),
            readings=_sweep_readings(_n),
            figures=[
                report(f, caption="../report/sweep_figure.rst", category="Design-space sweeps", subcategory=_n,
                       labels={"sweep": _n, "figure": os.path.basename(f)[:-4], "file": os.path.relpath(f, "results")})
                for f in _sweep_figures(_n)
            ],
        params:
            sweep=_n,
            spec=config["sweeps"][_n],
            dataset=lambda w, input: os.path.dirname(os.path.dirname(input.blocks[0])),  # results/sweeps/<sweep>
            figures=sweep_figure_specs(_n),
        log:
            f"logs/sweeps/{_n}/summary.log",
        conda:
            "../envs/flexstudy.yaml"
        script:
            "../scripts/sweep_summary.py"

    if _sw.sensitivity:

        rule:
            name:
                f"sweep_sensitivity_{_n}"
            input:
                blocks=_sweep_block_files(_n),
            output:
                table=f"results/sweep_tables/{_n}/sensitivity.parquet",
                markdown=f"results/sweep_tables/{_n}/sensitivity.md",
                figure=report(f"results/figures/sweeps/{_n}/sensitivity.png", caption="../report/sweep_figure.rst",
                              category="Design-space sweeps", subcategory=_n,
                              labels={"sweep": _n, "figure": "sensitivity", "file": f"figures/sweeps/{_n}/sensitivity.png"}),
            params:
                sweep=_n,
                spec=config["sweeps"][_n],
                dataset=lambda w, input: os.path.dirname(os.path.dirname(input.blocks[0])),
            log:
                f"logs/sweeps/{_n}/sensitivity.log",
            conda:
                "../envs/flexstudy.yaml"
            script:
                "../scripts/sweep_sensitivity.py"
