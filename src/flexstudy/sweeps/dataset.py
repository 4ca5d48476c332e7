"""A sweep's dataset as one table, its summary, the readings a designer wants, Sobol' indices.

The dataset ``results/sweeps/<sweep>/`` is hive-partitioned by ``analysis``
(``analysis=design/<block>.parquet``, ...); :func:`read_dataset` reads it with
``pyarrow.dataset`` (DuckDB reads the same files with
``read_parquet('results/sweeps/<sweep>/analysis=*/*.parquet', hive_partitioning = true)``).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..errors import ConfigError

__all__ = ["read_dataset", "read_files", "remove_stale", "sort_rows", "feasible", "summary_table", "largest_feasible",
           "sobol_indices", "dgsm_indices"]


def _unified(dset):
    """The dataset with the union of its files' columns (an analysis with gradient columns beside one without:
    ``pyarrow.dataset`` would otherwise take the first file's columns only); the others' cells are null."""
    import pyarrow as pa

    frags = list(dset.get_fragments())
    if len(frags) < 2:
        return dset
    schema = pa.unify_schemas([dset.schema] + [f.physical_schema for f in frags])
    return dset.replace_schema(schema)


def read_dataset(path, analysis: str | None = None) -> pd.DataFrame:
    """The sweep dataset at ``path`` as one DataFrame (``analysis`` a column), rows in a canonical order."""
    import pyarrow.dataset as ds

    dset = _unified(ds.dataset(str(path), format="parquet", partitioning="hive"))
    flt = (ds.field("analysis") == analysis) if analysis else None
    df = dset.to_table(filter=flt).to_pandas()
    if "analysis" in df:
        df["analysis"] = df["analysis"].astype(str)
    return sort_rows(df)


def read_files(base, files) -> pd.DataFrame:
    """The rows of the given files of the dataset at ``base`` (``analysis`` from the hive path), canonical order."""
    import pyarrow.dataset as ds

    dset = _unified(ds.dataset([str(f) for f in files], format="parquet", partitioning="hive",
                               partition_base_dir=str(base)))
    df = dset.to_table().to_pandas()
    df["analysis"] = df["analysis"].astype(str)
    return sort_rows(df)


def remove_stale(base, files) -> list:
    """Delete the block files under ``base/analysis=*/`` that are not in ``files`` (left by an earlier
    configuration of the sweep, e.g. other block sizes), so that the dataset holds the current points only."""
    from pathlib import Path

    keep = {Path(f).resolve() for f in files}
    gone = []
    for f in sorted(Path(base).glob("analysis=*/*.parquet")):
        if f.resolve() not in keep:
            f.unlink()
            gone.append(str(f))
    return gone


def sort_rows(df: pd.DataFrame) -> pd.DataFrame:
    """Rows sorted by analysis and point id (the order does not depend on blocks or jobs)."""
    keys = [c for c in ("analysis", "point_id") if c in df.columns]
    return df.sort_values(keys, kind="stable").reset_index(drop=True)


def feasible(df: pd.DataFrame, include_invalid: bool = False) -> pd.Series:
    """Which rows are feasible: converged (the design met its target, the evaluated gains are stable) and, unless
    ``include_invalid``, inside the model's validity (``valid``, :mod:`flexstudy.validity`; a dataset without
    the column counts every row as valid)."""
    ok = df["converged"].astype(bool)
    if not include_invalid and "valid" in df.columns:
        ok = ok & df["valid"].astype(bool)
    return ok


def summary_table(df: pd.DataFrame, axes) -> pd.DataFrame:
    """Per analysis (and Omega, if an axis): points, converged share, how many converged points lie outside the
    model's validity (``invalid``) and how many are feasible (converged and valid), ranges of the gains,
    |rho|max and sigma of the converged points, the largest Liouville and periodicity residuals."""
    by = ["analysis"] + (["omega_over_pi"] if "omega_over_pi" in axes else [])
    rows = []
    gains = [c for c in df.columns if c[:2] in ("kp", "kd") and c[2:].isdigit()]
    for key, g in df.groupby(by, sort=True):
        key = key if isinstance(key, tuple) else (key,)
        row = dict(zip(by, key))
        ok = g[g["converged"]]
        row.update(points=int(len(g)), converged=int(len(ok)), converged_share=float(len(ok) / len(g)))
        if "valid" in g.columns:
            row.update(invalid=int((~ok["valid"].astype(bool)).sum()), feasible=int(feasible(g).sum()))
        for c in gains + ["rho_max", "decay_rate"]:
            row[f"{c}_min"] = float(ok[c].min()) if len(ok) else math.nan
            row[f"{c}_max"] = float(ok[c].max()) if len(ok) else math.nan
        if g["rho_min"].notna().any():
            row["decay_rate_min_best"] = float(g["decay_rate_min"].min())
        row["liouville_residual_max"] = float(g["liouville_residual"].max())
        pr = g["periodicity_residual"].dropna()
        row["periodicity_residual_max"] = float(pr.max()) if len(pr) else math.nan
        rows.append(row)
    return pd.DataFrame(rows)


def largest_feasible(df: pd.DataFrame, axis: str, others, limits: dict | None = None,
                     include_invalid: bool = False) -> pd.DataFrame:
    """Per combination of the ``others`` axes: the largest value of ``axis`` up to which every point is feasible.

    A point is feasible when it converged (the design met its target, or the evaluated gains are
    stable), lies inside the model's validity (:func:`feasible`; ``include_invalid`` drops this
    condition) and every column of ``limits`` is at most its bound.  ``largest`` is the largest value
    of ``axis`` such that every point at or below it is feasible (NaN when the smallest already is
    not), ``first_infeasible`` the smallest value that is not (NaN when none), ``feasible_points``
    and ``points`` the counts.
    """
    limits = limits or {}
    feas = feasible(df, include_invalid).copy()
    for col, bound in limits.items():
        if col not in df.columns:
            raise ConfigError(f"readings.limits: expected a column of the dataset {sorted(df.columns)}; got {col!r}")
        feas &= df[col].notna() & (df[col] <= bound)
    df = df.assign(_feasible=feas)
    rows = []
    groups = df.groupby(list(others), sort=True) if others else [((), df)]
    for key, g in groups:
        key = key if isinstance(key, tuple) else (key,)
        g = g.sort_values(axis)
        vals, ok = g[axis].to_numpy(), g["_feasible"].to_numpy()
        bad = np.where(~ok)[0]
        first_bad = int(bad[0]) if bad.size else None
        largest = vals[first_bad - 1] if first_bad not in (None, 0) else (vals[-1] if first_bad is None else math.nan)
        row = dict(zip(others, key))
        row.update({f"largest_{axis}": float(largest), f"first_infeasible_{axis}": float(vals[first_bad])
                    if first_bad is not None else math.nan, "feasible_points": int(ok.sum()), "points": int(ok.size)})
        rows.append(row)
    return pd.DataFrame(rows)


def sobol_indices(df: pd.DataFrame, problem: dict, outputs, resamples: int = 1000, confidence: float = 0.95,
                  seed: int = 0) -> pd.DataFrame:
    """First-order and total Sobol' indices (SALib, Saltelli's design) of ``outputs`` per parameter.

    ``df`` holds the rows of one analysis of a Saltelli-sampled sweep with ``sample_index`` the row
    of SALib's sample.  Returns parameter, output, S1, S1_conf, ST, ST_conf (half-widths of the
    ``confidence`` bootstrap intervals).
    """
    from SALib.analyze import sobol

    d = problem["num_vars"]
    df = df.sort_values("sample_index")
    n_rows = len(df)
    if n_rows % (d + 2) or not np.array_equal(df["sample_index"].to_numpy(), np.arange(n_rows)):
        raise ConfigError(f"sensitivity: expected the N (D + 2) rows 0..{n_rows - 1} of a Saltelli sample with D = {d}; "
                          f"got {n_rows} rows")
    rows = []
    for out in outputs:
        y = df[out].to_numpy(dtype=float)
        if not np.all(np.isfinite(y)):
            raise ConfigError(f"sensitivity: output {out!r} holds non-finite values at "
                              f"{int((~np.isfinite(y)).sum())} sample point(s)")
        res = sobol.analyze(problem, y, calc_second_order=False, num_resamples=int(resamples),
                            conf_level=float(confidence), print_to_console=False, seed=int(seed))
        for j, name in enumerate(problem["names"]):
            rows.append({"parameter": name, "output": out, "S1": float(res["S1"][j]), "S1_conf": float(res["S1_conf"][j]),
                         "ST": float(res["ST"][j]), "ST_conf": float(res["ST_conf"][j]),
                         "low": float(problem["bounds"][j][0]), "high": float(problem["bounds"][j][1])})
    return pd.DataFrame(rows)


def dgsm_indices(df: pd.DataFrame, problem: dict, derivatives: dict, scales: dict | None = None) -> pd.DataFrame:
    r"""Derivative-based global sensitivity measures (DGSM) of a Saltelli sample and their bounds on the total indices.

    For an output :math:`f` and a parameter :math:`x_i` uniform on :math:`[a_i, b_i]`,
    :math:`\nu_i = E[(\partial f/\partial x_i)^2]` and, by the Poincaré inequality of the uniform
    distribution (constant :math:`(b_i - a_i)^2/\pi^2`; Sobol' & Kucherenko 2009, Lamboni et al. 2013),

    .. math::
        S_{T_i} \le \frac{\nu_i\,(b_i - a_i)^2}{\pi^2\,\mathrm{Var} f}.

    :math:`\nu_i` is the mean over every row of the sample (each row of Saltelli's design is a
    uniform point of the box); :math:`\mathrm{Var} f` is SALib's (the variance over the rows of its
    matrices A and B), so the bound and SALib's :math:`S_{T_i}` share their denominator.  For a
    ``log`` axis (:math:`x = a (b/a)^u`, :math:`u` uniform on [0, 1]) the bound is that of :math:`u`,
    :math:`E[(\partial f/\partial x_i\; x_i \ln(b_i/a_i))^2]/(\pi^2 \mathrm{Var} f)`, and ``dgsm_nu``
    still :math:`E[(\partial f/\partial x_i)^2]`.

    Parameters
    ----------
    df : DataFrame
        The rows of one analysis of a Saltelli-sampled sweep (``sample_index`` the row of the sample),
        with the parameters' columns (``problem["names"]``), the outputs and their derivatives.
    problem : dict
        SALib's problem (:func:`flexstudy.sweeps.spec.salib_problem`).
    derivatives : dict
        ``{output: {parameter: column of the output's derivative}}``.
    scales : dict, optional
        ``{parameter: "linear" | "log"}`` (default linear).

    Returns
    -------
    DataFrame
        parameter, output, dgsm_nu (units of the output squared per unit of the parameter squared),
        dgsm_bound (the bound on the total index, unitless), dgsm_rows (rows averaged).

    Raises
    ------
    ConfigError
        For a sample that is not Saltelli's N (D + 2) rows, or a derivative or output that is not finite.
    """
    d = problem["num_vars"]
    df = df.sort_values("sample_index")
    n_rows = len(df)
    idx = df["sample_index"].to_numpy()
    if n_rows == 0 or n_rows % (d + 2) or not np.array_equal(idx, np.arange(n_rows)):
        raise ConfigError(f"sensitivity.dgsm: expected the N (D + 2) rows 0..{n_rows - 1} of a Saltelli sample with "
                          f"D = {d}; got {n_rows} rows")
    scales = scales or {}
    ab = (idx % (d + 2) == 0) | (idx % (d + 2) == d + 1)  # SALib's rows of A and B
    rows = []
    for out, cols in derivatives.items():
        y = df[out].to_numpy(dtype=float)
        if not np.all(np.isfinite(y)):
            raise ConfigError(f"sensitivity.dgsm: output {out!r} holds non-finite values at "
                              f"{int((~np.isfinite(y)).sum())} sample point(s)")
        var = float(np.var(y[ab]))
        if not var > 0:
            raise ConfigError(f"sensitivity.dgsm: output {out!r} is constant over the sample (no variance to bound)")
        for j, name in enumerate(problem["names"]):
            g = df[cols[name]].to_numpy(dtype=float)
            if not np.all(np.isfinite(g)):
                raise ConfigError(f"sensitivity.dgsm: column {cols[name]!r} holds {int((~np.isfinite(g)).sum())} "
                                  "null or non-finite value(s) (see gradient_reason)")
            lo, hi = (float(v) for v in problem["bounds"][j])
            if scales.get(name, "linear") == "log":
                du = g * df[name].to_numpy(dtype=float) * math.log(hi / lo)
            else:
                du = g * (hi - lo)
            nu = float(np.mean(g ** 2))
            bound = float(np.mean(du ** 2)) / (math.pi ** 2 * var)
            rows.append({"parameter": name, "output": out, "dgsm_nu": nu, "dgsm_bound": bound, "dgsm_rows": n_rows})
    return pd.DataFrame(rows)
