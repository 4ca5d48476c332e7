"""Sobol' indices (and DGSM, when asked) of a Saltelli-sampled sweep (rule sweep_sensitivity_<sweep>)."""

from flexstudy.io import setup_logging, write_parquet, write_text
from flexstudy.report.plots import save
from flexstudy.report.plots.sweeps import fig_sensitivity
from flexstudy.sweeps.dataset import dgsm_indices, read_files, sobol_indices
from flexstudy.sweeps.gradients import dgsm_derivatives
from flexstudy.sweeps.spec import resolve_sweep, salib_problem

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
sw = resolve_sweep(sm.params.sweep, dict(sm.params.spec), source="config", check=False)
spec = sw.sensitivity
df = read_files(sm.params.dataset, sm.input.blocks)
df = df[df["analysis"] == spec["analysis"]]
problem = salib_problem(sw)
tab = sobol_indices(df, problem, spec["outputs"], resamples=spec.get("resamples", 1000),
                    confidence=spec.get("confidence", 0.95), seed=sw.seed)
note = ""
if spec.get("dgsm"):
    dg = dgsm_indices(df, problem, dgsm_derivatives(sw, spec["outputs"]), {a.column: a.scale for a in sw.sampled_axes})
    tab = tab.merge(dg, on=["parameter", "output"], how="left", validate="one_to_one")
    simple = int(df["gradient_simple"].astype(bool).sum())
    note = (f"; DGSM: dgsm_nu = E[(df/dx)^2] over the {len(df)} rows ({simple} with a simple top multiplier), "
            "dgsm_bound = dgsm_nu (b - a)^2 / (pi^2 Var f) >= ST")
write_parquet(tab, sm.output.table, metadata={"sweep": sw.name, "sensitivity": spec, "base_samples": sw.sample_n})
conf = spec.get("confidence", 0.95)
write_text(f"Sobol' indices of {', '.join(spec['outputs'])} ({spec['analysis']}, Saltelli N = {sw.sample_n}, "
           f"{len(df)} evaluations; conf: half-width of the {conf:g} bootstrap interval{note})\n\n"
           + tab.to_markdown(index=False, floatfmt=".4g") + "\n", sm.output.markdown)
save(fig_sensitivity(tab, title=f"{sw.name}: Sobol' indices (Saltelli N = {sw.sample_n})"), sm.output.figure)
log.info("Sobol' indices:\n%s", tab.to_string())
