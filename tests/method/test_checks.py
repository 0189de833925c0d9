"""The checks beyond the paper (chitah.method.checks): one interface, run in place."""

from types import SimpleNamespace

import numpy as np
import pytest

from chitah.columns import COLUMNS
from chitah.method.attempt import Attempt, ImageFit, QuasarImage
from chitah.method.checks import (
    CHECKS,
    CaseConflict,
    Check,
    FaintImages,
    FluxExcess,
    Unresolved,
    run_checks,
)
from chitah.method.settings import GROUPS, Settings

ALL = [c for stage in CHECKS.values() for c in stage]


def test_every_check_reads_its_own_settings_and_the_paper_turns_it_off():
    beyond = set(GROUPS["checks beyond the paper"])
    names = {f for c in ALL for f in c.settings}
    assert names <= beyond
    statuses = [c.status for c in ALL if c.status]
    assert len(statuses) == len(set(statuses))
    for c in ALL:
        assert not c.enabled(Settings.paper()), c
    columns = {c[0] for c in COLUMNS}
    assert all(c.column in columns for c in ALL if c.column)


def _attempt(kind="double", case=1, x=(1.0, -0.4), peak=None, snr=None, flux=None):
    a = Attempt("bluer", kind=kind, case=case)
    n = len(x)
    a.images = ImageFit(np.array(x, float), np.zeros(n),
                        np.ones(n) if flux is None else np.array(flux, float),
                        np.ones(n) if snr is None else np.array(snr, float))
    a.center, a.fwhm = np.zeros(2), 0.8
    a.phot = QuasarImage(None, None, None, None, cx=20.0, cy=20.0, scale=0.2)
    a.peak_z = peak if peak is not None else (20.0 + x[0] / 0.2, 20.0)
    return a


class _RejectAll(Check):
    status, settings = "first", ("max_extended",)

    def applies(self, a):
        return True

    def rejects(self, a, value, settings):
        return True


class _Measure(Check):
    settings, measured_when_off = ("max_extended",), True

    def __init__(self):
        self.seen = []

    def applies(self, a):
        return True

    def measure(self, a, settings):
        self.seen.append(a)

    def rejects(self, a, value, settings):
        raise AssertionError("a rejected attempt is not rejected again")


def test_a_rejected_attempt_keeps_its_first_status_and_is_still_measured():
    a, b, failed = _attempt(), _attempt(), _attempt()
    failed.status = "bad_fit"
    m = _Measure()
    run_checks([a, None, b, failed], Settings(), "before_fit", checks=[_RejectAll(), m])
    assert a.status == b.status == "first" and failed.status == "bad_fit"
    assert m.seen == [a, b]  # not the one that was not "ok" to begin with


def test_case_conflict_the_brightest_z_pixel_must_be_an_image_not_the_centre():
    s = Settings(max_peak_offset=0.5)
    on_image = _attempt(case=2)
    on_centre = _attempt(case=2, peak=(20.0, 20.0))
    far = _attempt(case=4, peak=(20.0, 35.0))
    case1 = _attempt(case=1, peak=(20.0, 20.0))  # its brightest z pixel is the lens's
    run_checks([on_image, on_centre, far, case1], s, "before_fit", checks=[CaseConflict()])
    assert [a.status for a in (on_image, on_centre, far, case1)] == \
        ["ok", "case_conflict", "case_conflict", "ok"]
    off = _attempt(case=2, peak=(20.0, 20.0))
    run_checks([off], s.with_(max_peak_offset=0.0), "before_fit", checks=[CaseConflict()])
    assert off.status == "ok"


def test_unresolved_compares_the_einstein_radius_with_the_psf():
    small, large = _attempt(), _attempt()
    small.fit, large.fit = SimpleNamespace(theta_e=0.3), SimpleNamespace(theta_e=0.5)
    run_checks([small, large], Settings(theta_e_min_fwhm=0.5), "after_fit",
               checks=[Unresolved()])
    assert small.status == "unresolved" and large.status == "ok"  # 0.5 x 0.8" = 0.4"


def test_faint_images_every_image_in_the_model_must_be_detected():
    s = Settings(min_snr=3.0, double_min_snr=5.0)
    double, faint_double = _attempt(snr=(20.0, 6.0)), _attempt(snr=(20.0, 4.0))
    # 4 sigma: enough for a quad's images
    quad = _attempt(kind="quad", x=(1.0, -1.0, 0.1, 0.2), snr=(20.0, 9.0, 4.0, 3.5))
    faint_quad = _attempt(kind="quad", x=(1.0, -1.0, 0.1, 0.2), snr=(20.0, 9.0, 4.0, 2.0))
    run_checks([double, faint_double, quad, faint_quad], s, "configured",
               checks=[FaintImages()])
    assert [a.status for a in (double, faint_double, quad, faint_quad)] == \
        ["ok", "faint_images", "ok", "faint_images"]
    off = _attempt(snr=(20.0, 1.0))
    run_checks([off], Settings.paper(), "configured", checks=[FaintImages()])
    assert off.status == "ok"


def test_a_bright_inner_image_on_the_galaxy_centre_is_vetoed_only_where_the_galaxy_dominates():
    """The SIS says F_in / F_out = r_in / r_out: a "double" whose inner image sits 0.05"
    from the light centre with half the outer's flux is 3.3 mag too bright; an image
    pair with the SIS's own ratio has 0.  In Cases 2 and 4 (the quasar outshines the
    lens in z) the light centre is pulled onto quasar light: not checked there."""
    s = Settings(max_flux_excess=3.0)
    core = _attempt(x=(2.0, -0.05), flux=(1.0, 0.5))
    sis = _attempt(x=(2.0, -0.4), flux=(1.0, 0.2))
    quasar_dominated = _attempt(case=2, x=(2.0, -0.05), flux=(1.0, 0.5))
    run_checks([core, sis, quasar_dominated], s, "before_fit", checks=[FluxExcess()])
    assert core.status == "flux_excess" and "3.3 mag" in core.note
    assert core.flux_excess == pytest.approx(2.5 * np.log10(0.5 / (0.05 / 2.0)))
    assert sis.status == "ok" and abs(sis.flux_excess) < 1e-12
    assert quasar_dominated.status == "ok" and np.isnan(quasar_dominated.flux_excess)
    off = _attempt(x=(2.0, -0.05), flux=(1.0, 0.5))
    run_checks([off], Settings.paper(), "before_fit", checks=[FluxExcess()])
    assert off.status == "ok" and off.flux_excess > 3  # recorded with the veto off
    # Case 3 (a redder quasar, the lens still brighter in its band) is checked, Case 4 not
    case3, case4 = (_attempt(case=c, x=(2.0, -0.05), flux=(1.0, 0.5)) for c in (3, 4))
    run_checks([case3, case4], s, "before_fit", checks=[FluxExcess()])
    assert case3.status == "flux_excess" and case4.status == "ok"


def test_the_flux_excess_veto_is_one_whose_fit_is_recorded_and_can_be_taken_back():
    from chitah.evaluation.evaluate import ALLOWABLE
    from chitah.method.alternatives import Templates
    from chitah.method.checks import VETOES

    assert any(isinstance(c, FluxExcess) for c in CHECKS["before_fit"])
    assert "flux_excess" in VETOES and "flux_excess" in ALLOWABLE
    assert "flux_excess" in Templates.mends


def test_flux_excess_is_nan_for_a_flux_that_is_not_positive_and_inf_on_the_centre():
    assert np.isnan(FluxExcess.excess([2.0, -0.4], [0.0, 0.0], [1.0, -0.1], (0.0, 0.0)))
    assert FluxExcess.excess([2.0, 0.0], [0.0, 0.0], [1.0, 0.1], (0.0, 0.0)) == np.inf
    # which image is inner is decided by the radii, not by the order or the fluxes
    assert FluxExcess.excess([-0.4, 2.0], [0.0, 0.0], [0.2, 1.0], (0.0, 0.0)) == \
        pytest.approx(0.0, abs=1e-12)
