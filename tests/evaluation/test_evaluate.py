"""TPR / FPR / ROC and the decision logic on hand-built catalogues."""

import json
import re
from pathlib import Path

import numpy as np
import pytest
from astropy.table import Table

from chitah.evaluation.evaluate import accepted, diagnose, evaluate, rates, right_model
from chitah.method.classify import Attempt, decide
from chitah.method.settings import Settings


def _cat(rows):
    """rows: (kind_1, chi2_1, status_1, kind_2, chi2_2, status_2)."""
    t = Table(rows=rows, names=("kind_1", "chi2_1", "status_1", "kind_2", "chi2_2", "status_2"))
    n = len(t)
    for col, val in (("case_1", 1), ("case_2", 3), ("case", 1), ("status", "ok"),
                     ("light_x", 0.0), ("light_y", 0.0)):
        t[col] = [val] * n
    t["img_x"] = np.zeros((n, 4))
    t["img_y"] = np.zeros((n, 4))
    return t


def _truth(types, groups=None, seps=None):
    n = len(types)
    t = Table({"type": types, "group": groups or ["bright"] * n, "sep": seps or ["large"] * n,
               "theta_e": np.full(n, 1.5), "dud_kind": ["chance" if x == "dud" else ""
                                                        for x in types],
               "expected_case": [0 if x == "dud" else 1 for x in types],
               "n_images": [4 if x == "quad" else 2 if x == "double" else 0 for x in types],
               "light_x": np.zeros(n), "light_y": np.zeros(n)})
    t["img_x"] = np.zeros((n, 4))
    t["img_y"] = np.zeros((n, 4))
    return t


CAT = _cat([
    ("quad", 0.5, "ok", "quad", 9.0, "ok"),      # quad 1: found at 1
    ("quad", 3.0, "ok", "quad", 9.0, "ok"),      # quad 2: found at 4
    ("quad", 6.0, "ok", "quad", 9.0, "ok"),      # quad 3: found at 7
    ("double", 0.5, "ok", "quad", 9.0, "ok"),    # quad 4: taken for a double
    ("quad", 2.0, "ok", "quad", 9.0, "ok"),      # dud: a quad FP from chi2_th = 2
    ("double", 0.5, "ok", "double", 5.0, "ok"),  # dud: a double FP
    ("quad", 10.0, "ok", "quad", 12.0, "ok"),    # dud
    ("none", np.nan, "no_peak", "none", np.nan, "no_peak"),  # dud that failed
    ("double", 0.3, "ok", "double", 3.0, "ok"),  # double 1: found
    ("quad", 1.5, "ok", "double", 0.2, "ok"),    # double 2: a quad FP (at chi2_th >= 1.5)
])
TRUTH = _truth(["quad"] * 4 + ["dud"] * 4 + ["double"] * 2)


def test_quad_rates_by_hand():
    r = rates(TRUTH, CAT, "quad", [1.0, 4.0, 7.0])[("bright", "large")]
    assert r["n_pos"] == 4 and r["n_neg"] == 6  # 4 duds + 2 mock doubles
    assert r["tpr"].tolist() == [0.25, 0.5, 0.75]
    assert r["fpr"].tolist() == [0.0, 2 / 6, 2 / 6]


def test_double_rates_by_hand():
    r = rates(TRUTH, CAT, "double", [0.25, 1.0, 4.0])[("bright", "large")]
    assert r["n_pos"] == 2 and r["n_neg"] == 8  # 4 duds + 4 mock quads
    # double 2: attempt 1 is a quad (not a lens at chi2_quad = 4? 1.5 < 4: it is) -> quad
    assert r["tpr"].tolist() == [0.0, 0.5, 0.5]
    # FPs: the dud with a double at 0.5, and quad 4 taken for a double at 0.5
    assert r["fpr"].tolist() == [0.0, 2 / 8, 2 / 8]


def test_empty_panels_are_nan_and_groups_separate():
    truth = _truth(["quad", "quad", "dud"], groups=["bright", "faint", ""],
                   seps=["large", "small", ""])
    cat = _cat([("quad", 0.5, "ok", "quad", 9.0, "ok")] * 3)
    r = rates(truth, cat, "quad", [4.0])
    assert r[("bright", "large")]["tpr"].tolist() == [1.0]
    assert r[("faint", "small")]["tpr"].tolist() == [1.0]
    assert np.isnan(r[("ultrafaint", "large")]["tpr"][0])
    assert r[("bright", "large")]["fpr"].tolist() == [1.0]  # the one dud


def test_accepted_is_the_classifier_decision():
    rng = np.random.default_rng(0)
    rows, attempts = [], []
    for _ in range(400):
        pair = []
        for _ in range(2):
            a = Attempt("bluer", kind=str(rng.choice(["quad", "double"])),
                        chi2=float(rng.uniform(0, 8)),
                        status=str(rng.choice(["ok", "ok", "ok", "bad_fit"])))
            if a.status != "ok":
                a.chi2 = np.nan
            pair.append(a)
        attempts.append(pair)
        rows.append((pair[0].kind, pair[0].chi2, pair[0].status, pair[1].kind, pair[1].chi2,
                     pair[1].status))
    cat = _cat(rows)
    upgraded = 0
    for rule in (False, True):
        for th in ((4.0, 1.0), (2.0, 0.5), (7.0, 3.0)):
            s = Settings(chi2_quad=th[0], chi2_double=th[1], quad_over_double=rule)
            kind, lens, _ = accepted(cat, *th, quad_over_double=rule)
            for i, (a, b) in enumerate(attempts):
                pick = (a, b)[decide(a, b, s)]
                assert kind[i] == pick.kind
                assert lens[i] == pick.is_lens(s)
                upgraded += rule and a.is_lens(s) and a.kind == "double" and pick is b
    assert upgraded > 10  # the rule was exercised


def test_quad_over_double_follows_the_catalogue_settings():
    cat = _cat([("double", 0.5, "ok", "quad", 2.0, "ok")])
    assert accepted(cat)[0].tolist() == ["double"]  # no settings recorded: the paper's rule
    cat.meta["settings"] = json.dumps(Settings().to_dict())
    assert accepted(cat)[0].tolist() == ["quad"]
    cat.meta["settings"] = json.dumps(Settings.paper().to_dict())
    assert accepted(cat)[0].tolist() == ["double"]
    cat.meta["settings"] = Settings().to_dict()  # as read back from a catalogue file
    assert accepted(cat)[0].tolist() == ["quad"]
    first = Attempt("bluer", kind="double", chi2=0.5)
    second = Attempt("redder", kind="quad", chi2=2.0)
    assert decide(first, second, Settings()) == 1
    assert decide(first, second, Settings.paper()) == 0
    assert decide(first, Attempt("redder", kind="quad", chi2=5.0), Settings()) == 0


def test_evaluate_marks_and_diagnoses():
    res = evaluate(TRUTH, CAT, thresholds=[0.5, 1.0, 4.0, 7.0])
    m = res["roc"]["quad"]["bright"]["large"]["marked"]
    assert m["4.0"] == {"tpr": 0.5, "fpr": pytest.approx(2 / 6)}
    assert res["headline"]["quad_bright_large_chi2_4"]["tpr"] == 0.5
    assert res["failures"]["quad"]["found"] == 2 and res["failures"]["quad"]["kind"] == 1
    assert res["false_positives"]["chance"] == {"n": 4, "as_quad": 1, "as_double": 1}
    stage = diagnose(TRUTH, CAT)
    assert stage.tolist()[:4] == ["found", "found", "model", "kind"]


def test_study_catalogues_are_keyed_by_the_classifier_code(tmp_path):
    import chitah
    from chitah.evaluation.study import code_digest

    pkg = tmp_path / "chitah"
    for sub in ("lensmodel", "method", "evaluation"):
        (pkg / sub).mkdir(parents=True)
    (pkg / "method" / "classify.py").write_text("x = 1\n")
    (pkg / "lensmodel" / "fit.py").write_text("y = 2\n")
    (pkg / "evaluation" / "plots.py").write_text("z = 3\n")
    before = code_digest(pkg)
    assert code_digest(pkg) == before
    (pkg / "evaluation" / "plots.py").write_text("z = 4\n")  # figures change no catalogue
    assert code_digest(pkg) == before
    (pkg / "lensmodel" / "fit.py").write_text("y = 3\n")
    assert code_digest(pkg) != before
    (pkg / "method" / "classify.py").write_text("x = 2\n")
    assert code_digest(pkg) != before
    # by default the whole package: the classifier lives in chitah/method, not beside
    # the study module
    assert code_digest() == code_digest(Path(chitah.__file__).parent)
    assert len(code_digest()) == 8


def test_a_recorded_veto_can_be_switched_off_and_the_light_limit_holds():
    cat = _cat([("quad", 1.3, "fifth_source", "quad", 9.0, "ok"),
                ("double", 0.4, "ok", "", np.nan, "")])
    kind, lens, take2 = accepted(cat)
    assert kind.tolist() == ["quad", "double"] and lens.tolist() == [False, True]
    assert take2.tolist() == [True, False]  # the fitted attempt 2 scores better than a veto
    kind, lens, take2 = accepted(cat, allow=("fifth_source",))
    assert lens.tolist() == [True, True] and not take2.any()
    cat["status"] = ["ok", "underluminous"]
    assert accepted(cat)[1].tolist() == [False, False]
    assert accepted(cat, allow=("underluminous",))[1].tolist() == [False, True]
    with pytest.raises(ValueError, match="cannot switch off"):
        accepted(cat, allow=("bad_fit",))


@pytest.mark.parametrize("column", ["type", "group", "theta_e", "expected_case"])
def test_a_truth_table_without_a_column_is_named(column):
    truth = TRUTH.copy()
    del truth[column]
    with pytest.raises(ValueError, match=rf"truth table: no column\(s\) '{column}'"):
        evaluate(truth, CAT)


def test_chitah_evaluate_names_the_truth_file_and_the_missing_column(tmp_path, capsys):
    from chitah.cli import main

    truth = TRUTH.copy()
    truth["id"] = [str(i) for i in range(len(truth))]
    del truth["type"]
    path = tmp_path / "truth.ecsv"
    truth.write(path)
    assert main(["evaluate", str(tmp_path / "cat.h5"), "--truth", str(path),
                 "-o", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert f"{path}: truth table: no column(s) 'type'" in err, err
    assert not (tmp_path / "out").exists()  # nothing written before the check


def test_a_release_truth_table_without_ra_dec_or_that_is_not_there_is_named(tmp_path):
    from chitah.io.files import read_truth
    from chitah.steps.release import TRUTH_COLUMNS

    path = tmp_path / "truth.ecsv"
    Table({"id": ["a"], "type": ["quad"], "group": ["bright"], "sep": ["large"],
           "expected_case": [1], "ra": [150.0]}).write(path)
    with pytest.raises(ValueError, match=re.escape(f"{path}: truth table: no column(s) 'dec'")):
        read_truth(path, TRUTH_COLUMNS)
    with pytest.raises(ValueError, match=r"nowhere\.ecsv: cannot read the truth table"):
        read_truth(tmp_path / "nowhere.ecsv", TRUTH_COLUMNS)


def test_a_lens_found_with_a_model_that_is_not_its_own_is_not_a_right_model():
    """Two quads found at chi2_th = 4: one with its own theta_e and centre, one with
    theta_e three times the truth (a configuration of spurious sources); a double found
    with its centre 0.5" off."""
    cat = _cat([("quad", 0.5, "ok", "quad", 9.0, "ok"),
                ("quad", 1.0, "ok", "quad", 9.0, "ok"),
                ("double", 0.3, "ok", "double", 3.0, "ok"),
                ("quad", 9.0, "ok", "quad", 9.0, "ok")])
    cat["theta_e_circ"] = [1.4, 4.5, 1.5, 1.5]
    cat["mass_x"] = [0.05, 0.0, 0.5, 0.0]
    cat["mass_y"] = [0.0, 0.0, 0.0, 0.0]
    truth = _truth(["quad", "quad", "double", "dud"])
    truth["mass_x"] = [0.0, 0.0, 0.0, np.nan]
    truth["mass_y"] = [0.0, 0.0, 0.0, np.nan]
    assert right_model(truth, cat).tolist() == [True, False, False, False]
    assert right_model(truth, cat, centre_tol=0.6).tolist() == [True, False, True, False]
    head = evaluate(truth, cat)["headline"]
    assert head["quad_bright_large_chi2_4"]["tpr"] == 1.0
    assert head["quad_bright_large_chi2_4"]["tpr_right_model"] == 0.5
    assert head["double_bright_large_chi2_1"]["tpr_right_model"] == 0.0
    assert right_model(TRUTH, CAT) is None  # no mass columns: not computed
    assert "tpr_right_model" not in evaluate(TRUTH, CAT)["headline"]["quad_bright_large_chi2_4"]
