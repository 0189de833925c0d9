"""The performance study as files: mocks -> catalogue -> evaluation, with reuse.

``run_study`` makes (or reuses) the mock stack and truth table of a simulation
configuration, classifies it with a given :class:`~chitah.method.settings.Settings` (always with
``retry_all`` so that any threshold can be evaluated), and writes the evaluation (JSON,
ECSV) and the figures.  Files are keyed by the hashes of their inputs, so changing the
classifier reuses the mocks and changing nothing reuses everything.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
from astropy.table import Table

from ..io.catalog import read_catalog
from ..io.files import check_not_input, write_table
from ..io.stack import write_stack
from ..method.settings import Settings
from ..progress import Progress
from ..provenance import source_digest
from ..sim.simulate import PopulationConfig, SurveyConfig, simulate, truth_table
from ..steps.classify import classify_stack
from .evaluate import evaluate
from .plots import roc_figure, tpr_theta_e_figure

__all__ = ["code_digest", "run_study", "write_mocks"]


def _digest(obj):
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:12]


def code_digest(package_dir=None):
    """Short SHA-256 of the classifier's source (every ``.py`` under the ``chitah``
    package, ``package_dir``, except the study, plotting, evaluation and command-line
    modules): a catalogue made by other code is not reused even when the settings are the
    same."""
    return source_digest(package_dir, exclude=_NOT_CLASSIFIER)[:8]


#: Modules (relative to the package) that do not change what a catalogue holds.
_NOT_CLASSIFIER = {"cli.py", "evaluation/study.py", "evaluation/plots.py",
                   "evaluation/figures.py", "evaluation/evaluate.py"}


def write_mocks(stack_path, truth_path, *, n_quads, n_doubles, n_duds, survey=None,
                population=None, seed=1, progress=True):
    """Simulate and write a mock stack (Contract 1) and its truth table (ECSV)."""
    check_not_input(truth_path, [stack_path], what="the truth table")
    n = n_quads + n_doubles + n_duds
    bar = Progress(n, "simulate", enabled=progress)
    sim = simulate(n_quads, n_doubles, n_duds, survey=survey, population=population, seed=seed,
                   progress=bar.update)
    bar.close()
    objects = np.zeros(n, dtype=[("id", "U16")])
    objects["id"] = sim["ids"]
    write_stack(stack_path, objects, sim["images"], sim["psfs"], sim["pixel_scale"], "g", "z",
                variances=sim["variances"], attrs={"simulation": json.dumps(sim["config"])})
    table = truth_table(sim["truth"])
    table.meta["simulation"] = sim["config"]
    write_table(table, truth_path)
    return sim["config"]


def write_tables(result, path):
    """Write the ROC curves of a study result as an ECSV table.

    Parameters
    ----------
    result : dict
        A study's result (``"roc"`` and ``"thresholds"``).
    path : str or path-like
        The ``.ecsv`` file to write.
    """
    rows = []
    for kind, groups in result["roc"].items():
        for g, seps in groups.items():
            for s, v in seps.items():
                for t, tpr, fpr in zip(result["thresholds"], v["tpr"], v["fpr"], strict=True):
                    rows.append((kind, g, s, t, tpr, fpr, v["n_pos"], v["n_neg"]))
    Table(rows=rows, names=("kind", "group", "sep", "chi2_th", "tpr", "fpr", "n_pos", "n_neg")) \
        .write(path, format="ascii.ecsv", overwrite=True)


def run_study(out_dir, *, psf="gaussian", n_quads=2000, n_doubles=3000, n_duds=400, seed=1,
              settings=None, jobs=1, label=None, progress=True, population=None):
    """Run (or reuse) the whole study; returns the evaluation dict.

    Files in ``out_dir``: ``mocks_<h>.h5`` and ``truth_<h>.ecsv`` (per simulation),
    ``catalogue_<h>_<s>_<c>.h5`` (per settings and classifier code, :func:`code_digest`),
    and ``<label>.json``, ``<label>.ecsv``,
    ``<label>_roc.png``, ``<label>_tpr_theta_e.png`` (label default: ``psf``).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    survey = SurveyConfig(psf=psf)
    population = population or PopulationConfig()
    sim_key = _digest({"survey": survey, "population": population, "seed": seed,
                       "n": [n_quads, n_doubles, n_duds]})
    stack, truth_path = out / f"mocks_{sim_key}.h5", out / f"truth_{sim_key}.ecsv"
    if not (stack.exists() and truth_path.exists()):
        write_mocks(stack, truth_path, n_quads=n_quads, n_doubles=n_doubles, n_duds=n_duds,
                    survey=survey, population=population, seed=seed, progress=progress)
    settings = (settings or Settings()).with_(retry_all=True)
    cat_path = out / f"catalogue_{sim_key}_{settings.digest()}_{code_digest()}.h5"
    if not cat_path.exists():
        classify_stack(stack, cat_path, settings=settings, jobs=jobs, progress=progress)
    truth = Table.read(truth_path, format="ascii.ecsv")
    cat = read_catalog(cat_path)
    result = evaluate(truth, cat)
    label = label or psf
    result["label"] = label
    result["settings"] = settings.to_dict()
    result["simulation"] = {"psf": psf, "n_quads": n_quads, "n_doubles": n_doubles,
                            "n_duds": n_duds, "seed": seed, "key": sim_key}
    with open(out / f"{label}.json", "w") as fh:
        json.dump(result, fh, indent=1)
    write_tables(result, out / f"{label}.ecsv")
    title = f"{label}: {psf} PSF mocks, settings {settings.digest()}"
    roc_figure(result, out / f"{label}_roc.png", title)
    tpr_theta_e_figure(result, out / f"{label}_tpr_theta_e.png", title)
    return result
