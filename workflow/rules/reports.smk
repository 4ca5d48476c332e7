# Paper tables and figures, built from the stage tables only (no ODE is integrated here).


# One table job per study builds every configured table of the study (one process: the stage tables
# are read once); each table is one registered kind (flexstudy.tables.TABLE_KINDS).
for _sid in TABLE_STUDIES:

    rule:
        name:
            f"tables_{_sid}"
        input:
            table_inputs(_sid),
        output:
            [f"results/tables/{name}.{ext}" for name in STUDIES[_sid]["tables"] for ext in ("parquet", "md")]
            + [
                report(
                    f"results/tables/{name}.html",
                    caption="../report/table.rst",
                    category="Tables",
                    subcategory=_sid,
                    labels={"table": name, "caption": spec.get("caption", name)},
                )
                for name, spec in STUDIES[_sid]["tables"].items()
            ],
        params:
            tables=table_params(_sid),
        log:
            f"logs/tables/{_sid}.log",
        conda:
            "../envs/flexstudy.yaml"
        script:
            "../scripts/tables.py"


# One figure job per study draws every configured figure of the study (one process: matplotlib and the
# tables are loaded once); each figure is one registered kind (flexstudy.plots.registry).
for _sid in FIGURE_STUDIES:

    rule:
        name:
            f"figures_{_sid}"
        input:
            figure_inputs(_sid),
        output:
            [
                report(
                    f"results/figures/{name}.png",
                    caption="../report/figure.rst",
                    category="Figures",
                    subcategory=_sid,
                    labels={"figure": name, "caption": spec.get("caption", name)},
                )
                for name, spec in STUDIES[_sid]["figures"].items()
            ],
        params:
            study=_sid,
            figures=STUDIES[_sid]["figures"],
            files=figure_files(_sid),
            labels=arm_labels(ARMS[_sid]),
        log:
            f"logs/figures/{_sid}.log",
        conda:
            "../envs/flexstudy.yaml"
        script:
            "../scripts/figures.py"
