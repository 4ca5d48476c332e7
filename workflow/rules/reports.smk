# Paper tables and figures, built from the stage tables only (no ODE is integrated here).


rule table:
    input:
        unpack(table_inputs),
    output:
        parquet="results/tables/{table}.parquet",
        markdown="results/tables/{table}.md",
        html=report(
            "results/tables/{table}.html",
            caption="../report/table.rst",
            category="Tables",
            subcategory=lambda w: study_of("tables", w.table)[0],
        ),
    params:
        table=table_params,
    log:
        "logs/tables/{table}.log",
    conda:
        "../envs/flexstudy.yaml"
    script:
        "../scripts/table.py"


rule figure:
    input:
        unpack(figure_inputs),
    output:
        report(
            "results/figures/{figure}.png",
            caption="../report/figure.rst",
            category="Figures",
            subcategory=lambda w: study_of("figures", w.figure)[0],
        ),
    params:
        figure=figure_params,
    log:
        "logs/figures/{figure}.log",
    conda:
        "../envs/flexstudy.yaml"
    script:
        "../scripts/figure.py"
