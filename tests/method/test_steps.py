"""The steps beyond the paper (chitah.method.step.Step): one interface, each one class.

The checks have their own tests (test_checks.py); the proposals of other point sources
and the steps of the lens stage are exercised on mock lenses in test_classify.py and
test_pointsources.py.  Here: what every step declares, and what the passes that run the
image stage again (templates, the other case) and the image-plane refinement decide.
"""

from dataclasses import fields

import numpy as np
import pytest

from chitah.columns import COLUMNS, FLAGS
from chitah.method.alternatives import AGAIN, MergedDouble, QuadFromDouble, SourceFit, Templates
from chitah.method.attempt import Attempt, ImageFit
from chitah.method.classify import STEPS
from chitah.method.lensstage import ImagePlane, lens_stage
from chitah.method.pointsources import PointSources
from chitah.method.quad_double import classify_configuration
from chitah.method.settings import PAPER, Settings

NAMES = {f.name for f in fields(Settings)}


@pytest.mark.parametrize("step", STEPS, ids=lambda s: s.name)
def test_every_step_declares_what_it_reads_sets_and_fills(step):
    assert set(step.settings) <= NAMES
    if step.settings:  # (a step without settings only records: it is never "on")
        assert step.settings[0] in PAPER  # the paper's value of its switch is set explicitly
    assert not step.enabled(Settings.paper())  # the paper: its stages only
    assert step.flag is None or step.flag in FLAGS
    assert set(step.columns) <= {c[0] for c in COLUMNS}


def test_the_default_runs_every_step():
    on = {s.name for s in STEPS if s.enabled(Settings())}
    assert on == {s.name for s in STEPS}
    assert len({s.name for s in STEPS}) == len(STEPS)  # each once
    own = {n for s in STEPS for n in s.settings if n in PAPER}
    turned_off = Settings(**{n: PAPER[n] for n in own})  # the paper's stages otherwise not
    assert Settings.paper() != turned_off
    assert not any(s.enabled(turned_off) for s in STEPS)


def _attempt(status="ok", kind="quad", chi2=9.0, case=1, templates=False):
    a = Attempt("bluer", status=status, kind=kind, chi2=chi2, case=case)
    a.templates = templates
    return a


def test_templates_retry_what_they_can_mend_and_keep_a_lens_as_it_is():
    t, s = Templates(), Settings()
    assert t.select(_attempt(status="extended"), s)  # lens residual left as extended light
    assert t.select(_attempt(chi2=9.0), s)  # fitted, not a lens
    assert not t.select(_attempt(status="no_peak"), s)  # nothing templates change
    assert not t.select(_attempt(chi2=1.0), s)  # a quad lens already
    double_lens = _attempt(kind="double", chi2=0.5)
    assert t.select(double_lens, s) and not t.select(double_lens, s.with_(
        quad_over_double=False))  # only where a quad could still replace it
    assert t.options(_attempt()) == {"templates": True}
    assert t.enabled(s) and not t.always(s) and t.always(s.with_(lens_templates="always"))
    assert not t.enabled(s.with_(lens_templates="always"))  # then no second pass
    assert t.better(_attempt(chi2=9.0), _attempt(chi2=2.0), s)
    assert not t.better(_attempt(chi2=2.0), _attempt(chi2=1.0), s)  # the first lens stays


def test_the_image_stage_is_run_again_with_templates_only():
    assert [p.name for p in AGAIN] == ["Templates"]


def test_a_new_attempt_is_fitted_only_where_a_lens_of_its_kind_could_win():
    t, s = Templates(), Settings()
    for kind in ("quad", "double"):  # anything fitted may replace a non-lens
        assert t.could_replace(_attempt(chi2=9.0), kind, s)
    double_lens = _attempt(kind="double", chi2=0.5)
    assert t.could_replace(double_lens, "quad", s)  # quad_over_double looks for a quad
    assert not t.could_replace(double_lens, "double", s)  # another double cannot win


def _configure(sources):
    """The Section 2.3 rule about a lens at pixel (20, 20)."""
    return classify_configuration(sources.x - 20.0, sources.y - 20.0, sources.flux,
                                  np.zeros(2))


def _fit_of(ps):
    """A SourceFit of ``ps`` (no image) about the lens at (20, 20), FWHM 4 px."""
    return SourceFit(ps, None, None, (20.0, 20.0), 4.0, {}, _configure(ps), _configure)


def test_a_double_by_the_rule_is_proposed_as_a_quad_with_the_same_sources():
    x, y = np.array([21.0, 10.0, 14.0, 25.0]), np.array([20.0, 20.5, 26.0, 14.0])
    flux = np.array([100.0, 80.0, 10.0, 5.0])
    ps = PointSources(x, y, flux, 1.0, np.zeros((41, 41)), 3, True, np.full(4, 5.0))
    fit = _fit_of(ps)
    assert fit.configuration.kind[0] == "double"
    step = QuadFromDouble()
    assert step.propose(fit, Settings()) is ps
    assert step.configuration(ps, fit).kind[0] == "quad"
    dark = PointSources(x, y, flux * np.array([1, 1, 1, -1]), 1.0, ps.model, 3, True)
    dark_fit = SourceFit(dark, None, None, (20.0, 20.0), 4.0, {}, fit.configuration,
                         _configure)  # the rule's verdict on the positive fluxes
    assert step.propose(dark_fit, Settings()) is None  # a negative B4 is no image


def test_sources_left_on_one_image_are_merged_into_a_double():
    # three sources within 1.2 px (FWHM 4 px, merging distance 2 px) and a counter-image
    x, y = np.array([30.0, 31.0, 30.2, 12.0]), np.array([30.0, 30.3, 31.0, 11.0])
    flux = np.array([500.0, 250.0, 250.0, 60.0])
    ps = PointSources(x, y, flux, 1.0, np.zeros((41, 41)), 3, True, np.full(4, 5.0))
    fit = _fit_of(ps)
    assert fit.configuration.kind[0] == "quad"  # B1 and B2 on one image: theta12 ~ 0
    step = MergedDouble()
    merged = step.propose(fit, Settings())
    assert merged is not None and np.sum(merged.flux > 0) == 2
    assert np.isclose(merged.flux.sum(), flux.sum()) and merged.flux.max() == 1000.0
    k = int(np.argmax(merged.flux))  # the flux-weighted place of the three
    assert np.isclose(merged.x[k], 30.3) and np.isclose(merged.y[k], 30.325)
    assert merged.x[3] == 12.0 and merged.flux[3] == 60.0  # the counter-image untouched
    assert step.configuration(merged, fit).kind[0] == "double"
    # none closer than the merging distance: nothing proposed; nor with merging off
    apart = PointSources(np.array([30.0, 10.0, 30.0, 10.0]), np.array([30.0, 30.0, 10.0, 10.0]),
                         flux, 1.0, ps.model, 3, True)
    assert step.propose(_fit_of(apart), Settings()) is None
    assert not step.enabled(Settings(merge_fwhm=0.0)) and step.enabled(Settings())
    # a quad with an unresolved pair keeps three bright images: not a double
    four = PointSources(np.array([30.0, 31.0, 10.0, 20.0]), np.array([20.0, 20.0, 20.0, 31.0]),
                        np.array([100.0, 90.0, 80.0, 70.0]), 1.0, ps.model, 3, True)
    assert step.merged(four, 2.0) is not None
    assert step.propose(_fit_of(four), Settings()) is None


def _ring_attempt():
    """Four images on one arc of the Einstein ring: Eq. (7) finds a source on the
    caustic's centre (every point of the ring maps there), no model has these images."""
    a = Attempt("bluer", kind="quad")
    phi = np.deg2rad([0.0, 40.0, 80.0, 120.0])
    a.images = ImageFit(1.2 * np.cos(phi), 1.2 * np.sin(phi), np.full(4, 100.0),
                        np.full(4, 50.0))
    a.center, a.fwhm = np.zeros(2), 0.8
    return a


def test_the_image_plane_refinement_removes_the_einstein_ring_degeneracy():
    paper, refined = _ring_attempt(), _ring_attempt()
    lens_stage([paper], Settings.paper())
    assert paper.status == "ok" and paper.chi2 < 4  # the source plane calls it a lens ...
    lens_stage([refined], Settings())
    assert ImagePlane().enabled(Settings()) and np.isnan(paper.chi2_image)
    assert not refined.chi2 < 4  # ... the image plane does not (no model has the images)
    assert refined.chi2_image == refined.chi2 or np.isfinite(refined.chi2_flux)
    assert refined.chi2_source_fit < 4


def test_the_lens_stage_fits_only_what_can_be_kept(monkeypatch):
    import chitah.method.classify as classify

    fitted = []
    monkeypatch.setattr(classify, "lens_stage",
                        lambda attempts, settings, **kw: fitted.extend(attempts))
    s, t0 = Settings(), np.zeros(1)
    main, ok_alt, vetoed_alt = _attempt(), _attempt(), _attempt(status="extended")
    main.alts = [ok_alt, vetoed_alt]
    classify._timed_lens_stage([main], s, [0], t0)
    # the recorded attempt is fitted also where a check rejected it; a rejected
    # alternative, which can never replace it, is not
    assert fitted == [main, ok_alt]
    fitted.clear()
    double, quad_alt = _attempt(kind="double"), _attempt()
    double.alts = [quad_alt]
    attempts = [double]
    classify._timed_lens_stage(attempts, s, [0], t0, wanted=lambda k, kind: kind == "quad")
    assert fitted == [quad_alt]  # a pass again: only a quad could win
    assert attempts == [quad_alt]  # the double, not fitted, scores infinite
