# Paper tables and figures, built from the stage tables only (no ODE is integrated here).


def table_inputs(w):
    sid, spec = study_of("tables", w.table)
    kind = spec["kind"]
    st = STUDIES[sid]
    cases = spec.get("cases", list(st["cases"]))
    if kind == "modal_constants":
        return {"modal": f"results/{sid}/modal_constants.parquet"}
    if kind == "first_iteration":
        return {"trials": f"results/{sid}/taguchi/{spec['case']}.parquet"}
    if kind in ("levels_after_first", "snr_history"):
        return {"levels": f"results/{sid}/taguchi_levels/{spec['case']}.parquet"}
    if kind == "gains":
        return {"gains": [f"results/{sid}/gains/{c}.parquet" for c in cases],
                "floquet": [f"results/{sid}/floquet/{c}.parquet" for c in cases]}
    if kind == "uncontrolled":
        return {"floquet": [f"results/{sid}/floquet/{c}.parquet" for c in cases]}
    raise ValueError(kind)


def table_params(w):
    sid, spec = study_of("tables", w.table)
    st = STUDIES[sid]
    cases = spec.get("cases", list(st["cases"]))
    rho_d = case_settings(sid, spec["case"])["rho_d"] if "case" in spec else None
    return {"study": sid, "spec": spec, "cases": cases, "rho_d": rho_d, "reference": st.get("reference")}


rule table:
    input:
        unpack(table_inputs),
    output:
        parquet="results/tables/{table}.parquet",
        markdown="results/tables/{table}.md",
    params:
        table=table_params,
    log:
        "logs/tables/{table}.log",
    script:
        "../scripts/table.py"


def figure_inputs(w):
    sid, spec = study_of("figures", w.figure)
    kind, cases = spec["kind"], spec["cases"]
    stage = {"mean_snr": ["taguchi_levels"], "periodic": ["periodic"], "tip_path": ["inverse"],
             "torque": ["inverse"], "convergence": ["taguchi_levels", "taguchi", "gains"],
             "transient": ["transient", "gains"]}[kind]
    return {s: [f"results/{sid}/{s}/{c}.parquet" for c in cases] for s in stage}


def figure_params(w):
    sid, spec = study_of("figures", w.figure)
    return {"study": sid, "spec": spec, "kind": ARMS[sid].kind}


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
    script:
        "../scripts/figure.py"
