# Paper tables and figures, built from the stage tables only (no ODE is integrated here), and the
# reproduction at a glance (results/summary.md) built from the tables.
# Report entries: one category per study (subcategories Tables and Figures), labelled by the paper item
# each reproduces (flexstudy.report.plots.labels.paper_item: "Table VI", "Fig. 3", else the kind), its case(s) and caption.
# Only lambdas here: plain functions beside rules trigger the linter's "Mixed rules and functions".
from flexstudy.report.captions import ORDER_LABEL, figure_caption, order_labels, table_caption
from flexstudy.report.plots.labels import paper_item

# the case label of a table: its `case`, else the cases it reads (kinds reading gains or Floquet tables)
_table_case = lambda sid, spec: (  # noqa: E731
    spec["case"] if "case" in spec
    else ", ".join(spec.get("cases", STUDIES[sid]["cases"]))
    if {"gains", "floquet"} & set(TABLE_KINDS[spec["kind"]].inputs) else ""
)
# an entry's position among the study's tables (figures): the natural order of their captions
# (Fig. 2 before Fig. 10), then the configuration's order
_positions = lambda sid, what: order_labels(  # noqa: E731
    STUDIES[sid][what], {n: sp.get("caption") or paper_item(n, sp) for n, sp in STUDIES[sid][what].items()})
_item_labels = lambda sid, name, spec, case, ext, what: {  # noqa: E731
    ORDER_LABEL: _positions(sid, what)[name],
    "reproduces": paper_item(name, spec),
    "case": case,
    "study": sid,
    "caption": spec.get("caption", name),
    "file": f"{name}.{ext}",
}


# One table job per study builds every configured table of the study (one process: the stage tables
# are read once); each table is one registered kind (flexstudy.report.tables.TABLE_KINDS).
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
                    caption=caption_file(f"table_{name}", table_caption(
                        name, spec, _sid, paper_item(name, spec), STUDIES[_sid].get("reference"),
                        _table_case(_sid, spec), arm_labels(ARMS[_sid]))),
                    category=_sid,
                    subcategory="Tables",
                    labels=_item_labels(_sid, name, spec, _table_case(_sid, spec), "html", "tables"),
                )
                for name, spec in STUDIES[_sid]["tables"].items()
            ],
        params:
            tables=table_params(_sid),
            labels={_sid: arm_labels(ARMS[_sid])},
        log:
            f"logs/tables/{_sid}.log",
        conda:
            "../envs/flexstudy.yaml"
        script:
            "../scripts/tables.py"


# One figure job per study draws every configured figure of the study (one process: matplotlib and the
# tables are loaded once); each figure is one registered kind (flexstudy.report.plots.registry).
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
                    caption=caption_file(f"figure_{name}", figure_caption(
                        name, spec, _sid, paper_item(name, spec), ", ".join(spec["cases"]), arm_labels(ARMS[_sid]))),
                    category=_sid,
                    subcategory="Figures",
                    labels=_item_labels(_sid, name, spec, ", ".join(spec["cases"]), "png", "figures"),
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


# The reproduction at a glance: every configured paper table, ours beside the printed values
# (flexstudy.report.summary); the report's landing page (workflow/report/workflow.rst) includes summary.rst.
_SUMMARY_TABLES = [(sid, name) for sid in TABLE_STUDIES for name in STUDIES[sid]["tables"]]


rule summary:
    input:
        tables=[f"results/tables/{name}.parquet" for _, name in _SUMMARY_TABLES],
    output:
        markdown="results/summary.md",
        rst="results/summary.rst",
        html=report(
            "results/summary.html",
            caption="../report/summary.rst",
            category="Summary",
            subcategory="Reproduction at a glance",
            labels={"reproduces": "reproduction at a glance", "study": ", ".join(TABLE_STUDIES) or "none",
                    "file": "summary.html"},
        ),
    params:
        tables=[{**STUDIES[sid]["tables"][name], "name": name, "study": sid} for sid, name in _SUMMARY_TABLES],
    log:
        "logs/summary.log",
    conda:
        "../envs/flexstudy.yaml"
    script:
        "../scripts/summary.py"
