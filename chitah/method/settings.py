"""Settings of the classification, with the paper's values as defaults."""

from __future__ import annotations

import hashlib
import json
import numbers
from dataclasses import asdict, dataclass, fields, replace

import numpy as np

__all__ = ["CHOICES", "GROUPS", "PAPER", "PRESETS", "RANGES", "REMOVED", "Settings",
           "config_schema", "removed_keys_message"]


@dataclass(frozen=True)
class Settings:
    """Every number the classifier uses.

    The defaults are the recommended configuration: the paper's method and thresholds
    with the measured improvements switched on (variance weights, merging of sources on
    one image, lens-residual templates, image-plane refinement, a flux term for quads).
    :meth:`paper` is the method exactly as published, the reference.

    Attributes
    ----------
    chi2_quad, chi2_double : float
        Thresholds ``chi2_th`` for potential quads and doubles (Section 4: ~4 and ~1).
    sigma_image, sigma_center : float
        ``sigma_image`` of Eq. (7) and ``sigma_c`` of Eq. (9) (arcsec).
    chi2_kind : {"paper", "tensor"}
        Source-plane chi^2 of Eqs. (7)-(8), or with the full magnification tensor.
    quad_model : {"sie", "sie_shear"}
        Mass model of potential quads (the paper: SIE).
    double_model : {"sis", "sie"}
        Mass model of potential doubles: the paper's SIS, or an SIE whose ellipticity has
        a Gaussian prior of width ``double_e_sigma`` per component
        (:func:`chitah.lensmodel.fit.fit_sie_double_batch`; with ``image_plane`` a model
        with more than two images fails).  Beyond the paper.
    double_e_sigma : float
        Width of that prior (dimensionless ellipticity ``(1 - q) / (1 + q)``).
    q_min : float
        Smallest axis ratio of the SIE.
    image_plane : bool
        Refine every fit with chi^2 below ``image_plane_below`` in the image plane
        (:mod:`chitah.lensmodel.imageplane`): the reported chi^2 is then the image-plane
        chi^2 (plus Eq. 9), infinite when the model cannot put an image at every observed
        one.  Beyond the paper; it removes the Einstein-ring degeneracy of Eq. (7).
    image_plane_below : float
        Source-plane chi^2 under which the image-plane refinement runs.
    tensor_restart : bool
        With ``image_plane``: where the refinement of a fit with source-plane chi^2 below
        ``chi2_quad`` fails (no model image reaches some observed one), start it again
        from the fit with the full magnification tensor (Oguri 2010), which near a fold
        usually has the right image topology.  Beyond the paper.
    flux_sigma : float
        With ``image_plane``: add the chi^2 of the image magnitudes against the model
        magnifications, with this scatter (mag) for microlensing, dust and time delays,
        a saddle image fainter than the others say left out (microlensing and
        millilensing most often demagnify a saddle); 0 leaves fluxes out (the paper).
        Beyond the paper (its Section 6 suggests it).
    flux_at_model : bool
        For the flux term, measure the image fluxes by point sources at the model's image
        positions (the rest of the point-source fit subtracted) rather than take the
        fitted ones: the two images of an unresolved fold or cusp pair share their flux
        badly when their positions are free.  Beyond the paper.
    flux_pair_fwhm : float
        For the flux term, images closer than this many PSF FWHM (model positions) are
        one measurement: their summed flux is compared with their summed magnification.
        0 compares every image.  Beyond the paper.
    (The flux term is for quads only: an SIE's flux ratio of a double is too loose a
    prediction, and real doubles break it; ``max_flux_excess`` bounds a double's inner
    image from above only.)
    gamma_max : float
        Largest external shear of ``sie_shear``.
    double_ratio, double_angle : float
        The Section 2.3 rule: ``B4/B1 < double_ratio`` and ``theta12 > double_angle`` (deg)
        make a potential double.
    n_sources : int
        Point sources fitted to the quasar image (the paper: 4).
    merge_fwhm : float
        Two fitted point sources closer than this many PSF FWHM describe one image: they
        are merged and the freed source restarted on the residual; a potential quad whose
        fit still ends with such sources is also tried with them merged, as a double
        where the rule then says double (0 disables both; the paper does not say what it
        did).
    centre_exclusion : float
        A point source that ends within this many PSF FWHM of the lens-light centroid is
        lens light, not a quasar image, when the refit with one more source there (a
        nuisance, left out of the configuration; :func:`chitah.method.pointsources.
        refit_off_centre`) makes a potential quad: the inner image of a double can lie
        near the centre.  0 (the paper) disables it.  Beyond the paper.
    outlier_ratio : float
        Likewise a source farther from the lens centroid than this many times the median
        distance of the other three (a neighbour, an edge artefact: no SIE quad of the
        study's mocks exceeds 2.6) is refitted as a nuisance, as an alternative for a
        potential quad.  0 disables it.  Beyond the paper.
    quad_from_double : bool
        A potential double by the Section 2.3 rule whose four sources all have positive
        flux is also fitted as a quad (SIE, image plane, flux term); with
        ``quad_over_double`` a quad lens wins, else the lower chi2 / chi2_th.  The rule's
        faint B4 is often a real fourth image.  Beyond the paper.
    recentre_fwhm : float
        The lens-light centroid is measured again with discs of this radius (PSF FWHM)
        about the fitted quasar images masked; where it moves by more than half a FWHM
        and the configuration stays a potential quad, the attempt with that centre is an
        alternative, kept where it fits better.  Where the images' colours differ
        (chromatic microlensing, dust) or the PSFs match imperfectly, the lens-light image
        keeps residuals at the images that pull the centroid onto the brightest one.  0
        disables it.  Beyond the paper.
    refit_below : float
        Quads with a finite image-plane chi2 below this are fitted once more from point
        sources restarted at the model's image positions (the rest of the fit
        subtracted), keeping the lower chi2 (a faint image on the lens light is often
        pulled off its place); 0 disables it.  Beyond the paper.
    max_extended : float
        Potential quads whose quasar image keeps more extended flux about the lens than
        this fraction of the images' flux (after the point sources, less 2 sigma of its
        noise; :func:`chitah.method.pointsources.extended_fraction`) get ``status =
        "extended"``: star-forming rings, spiral arms and colour gradients, not a quasar's
        point-like images.  0 disables it.  It would also reject a lensed quasar whose
        host's arc is that bright in the quasar image.  Beyond the paper.
    max_flux_excess : float
        Potential doubles whose inner image (the one nearer the lens-light centre) is
        brighter, relative to the outer, than a singular isothermal sphere allows by more
        than this many magnitudes get ``status = "flux_excess"`` (fitted for the record),
        in Cases 1 and 3 (the lens outshines the quasar in its band, so its light centre
        is its own).  An SIS images a source into ``F_in / F_out = r_in / r_out`` (radii
        from the lens centre): an "inner image" on the galaxy's own centre and nearly as
        bright as the outer one is the galaxy's core, not a demagnified quasar image.  The
        38 CASTLES doubles (HST photometry) reach +2.2 mag in F160W (rms 1.1 mag, most
        below 0), +2.5 in F555W and +2.65 in F814W, and blending with the lens in
        ground-based seeing adds to the measured inner flux.  0 disables it.  Beyond the
        paper.
    lens_templates : {"off", "best", "always"}
        Remove the lens-light residual shapes left in the quasar image (the lens image,
        its radial derivative, gradient and Laplacian: colour gradients, PSF mismatch,
        centring; :func:`chitah.method.pointsources.lens_templates`) before fitting the point
        sources, their amplitudes fitted away from the sources.  "best": only for objects
        that are not lenses without, keeping the better attempt.  Beyond the paper.
    theta_e_min_fwhm : float
        Einstein radii below this many PSF FWHM are not resolved lenses: such fits get
        ``status = "unresolved"``; 0 (the paper) accepts any.  0.75 removes a fifth of
        the false bright doubles on the study's mocks (compact pairs on a galaxy's core)
        and a quarter of the true small-separation ones (``docs/study.md``).
    min_snr : float
        Flux signal-to-noise every image that enters the lens model must have (all four
        of a potential quad, B1 and B2 of a double); 0 (the paper) accepts any.  Objects
        failing it get ``status = "faint_images"``.  Beyond the paper.
    double_min_snr : float
        The same for the two images of a potential double only (a 5 sigma detection is
        the usual limit; a star beside a galaxy often leaves a "second image" of 2-4
        sigma in the quasar image).  0 (the paper) accepts any.  Beyond the paper.
    centroid_radius : float
        Radius of the aperture of the lens-light first moments (arcsec).
    centroid_start : {"centre", "peak"}
        Where the recentring lens-light aperture starts: "centre", the cutout centre
        (the preselected galaxy), or "peak" (the paper's brightest-pixel start: the
        brightest z pixel in cases 1/3, the brightest ``L`` pixel in cases 2/4, where it
        can sit on a quasar image's residual and settle off the lens).  Beyond the paper.
    max_peak_offset : float
        Cases 2 and 4 say the quasar is brighter in z than the lens, so the brightest z
        pixel is a quasar image's.  Potential lenses of those cases whose brightest z
        pixel is farther than this many PSF FWHM from every image, or nearer than that
        to the lens centre, get ``status = "case_conflict"`` (a galaxy's core residual
        taken for a cross).  0 disables it.  Beyond the paper.
    smooth_peaks : bool
        Locate the brightest pixels of step b) and d) (and read alpha, beta) on images
        smoothed by the matched PSF; False is the paper's raw-pixel rule.
    use_variance : bool
        Weight the point-source fit by the inverse variance when the stack has one; False
        is the paper's uniform weighting.
    two_colour : bool
        Try only the colour hypotheses that the preselection's two-colour decomposition
        allows (:mod:`chitah.survey.decompose`; columns ``two_colour`` and ``red_point`` of a
        cutout stack, stacks without them are not gated): both where it found light of
        a second colour; an object of one colour (no quasar to be lensed) gets
        ``status = "one_colour"``.  A Case 3/4 double also needs that light point-like (a
        red quasar's two images; extended red light is the lens galaxy of a bluer
        quasar), else ``status = "red_extended"`` with its fit kept.  An object whose
        galaxy colour was outside the preselection's colour cut (``colour_in_range``
        False: it passed as two-coloured only) is tried as Cases 1/2 only.  Beyond the
        paper.
    light_limit : float
        Lenses whose red-band magnitude (of the whole object, when the cutout stack
        gives one) and Einstein radius have ``mag + 5 log10(theta_e / 1") >
        light_limit`` get ``status = "underluminous"``: theta_e grows as sigma^2 and the
        luminosity as sigma^4 (Faber-Jackson), so a galaxy of a given brightness cannot
        have a large Einstein radius.  Known lensed quasars (CASTLES, their lens galaxies
        alone) reach 21.9 in z; 22.5 is for i or z bands, 0 disables it.  Beyond the
        paper.
    retry : bool
        Classify the objects that fail as Cases 1/2 again as Cases 3/4.
    quad_over_double : bool
        When the Case 1/2 attempt is a double lens and the Case 3/4 attempt a quad lens,
        accept the quad (four images fitted by one SIE are stronger evidence than two by
        an SIS: a red quasar's quad read under the wrong colour hypothesis often leaves a
        "double"); the retry then also runs for first-stage doubles.  False is the paper's
        rule (the first lens wins).  Beyond the paper.
    retry_all : bool
        Run the Case 3/4 attempt for every object (so that the decision can be re-made
        at any threshold afterwards, as ``chitah evaluate`` does).
    max_bad_fraction : float
        Objects with more non-finite / masked pixels than this within 2.5" of the centre
        are not classified (status "nan_pixels"); fewer are classified from what is
        left, and flagged "masked" (and "edge" off a tile's edge).
    kernel_ratio_level, kernel_gauss_level : float
        Levels of the hybrid PSF-matching kernel (see :mod:`chitah.method.matching`).
    """

    chi2_quad: float = 4.0
    chi2_double: float = 1.0
    sigma_image: float = 0.2
    sigma_center: float = 0.2
    chi2_kind: str = "paper"
    quad_model: str = "sie"
    double_model: str = "sie"
    double_e_sigma: float = 0.3
    q_min: float = 0.2
    image_plane: bool = True
    image_plane_below: float = 10.0
    tensor_restart: bool = True
    flux_sigma: float = 0.7
    flux_at_model: bool = True
    flux_pair_fwhm: float = 0.5
    gamma_max: float = 0.3
    double_ratio: float = 0.2
    double_angle: float = 120.0
    n_sources: int = 4
    merge_fwhm: float = 0.5
    lens_templates: str = "best"
    centre_exclusion: float = 0.3
    outlier_ratio: float = 2.5
    quad_from_double: bool = True
    recentre_fwhm: float = 0.75
    refit_below: float = 8.0
    max_extended: float = 0.2
    max_flux_excess: float = 3.0
    min_snr: float = 0.0
    double_min_snr: float = 5.0
    theta_e_min_fwhm: float = 0.5
    centroid_radius: float = 1.0
    centroid_start: str = "centre"
    max_peak_offset: float = 0.5
    smooth_peaks: bool = False
    use_variance: bool = True
    two_colour: bool = True
    light_limit: float = 22.5
    retry: bool = True
    quad_over_double: bool = True
    retry_all: bool = False
    max_bad_fraction: float = 0.3
    kernel_ratio_level: float = 0.1
    kernel_gauss_level: float = 0.01

    def __post_init__(self):
        self._check_types()
        for name, choices in CHOICES.items():
            if getattr(self, name) not in choices:
                raise ValueError(f"Settings: {name} must be one of {list(choices)}, "
                                 f"got {getattr(self, name)!r}")
        for name, bounds in RANGES.items():
            v = getattr(self, name)
            if not _in_range(v, bounds):
                raise ValueError(f"Settings: {name} must be {_range_text(bounds)}, got {v!r}")
        if not self.kernel_gauss_level < self.kernel_ratio_level:
            raise ValueError("Settings: kernel_gauss_level must be below kernel_ratio_level")

    def _check_types(self):
        """Every field of the type its annotation names, the field named in the error
        (a YAML ``"4"`` is not the number 4)."""
        kinds = {"float": (numbers.Real, "a number"), "int": (numbers.Integral, "an integer"),
                 "bool": (bool, "true or false"), "str": (str, "a string")}
        for f in fields(self):
            v = getattr(self, f.name)
            kind, what = kinds.get(str(f.type), (object, ""))
            bad = not isinstance(v, kind) or (kind is not bool and isinstance(v, bool))
            if bad:
                raise ValueError(f"Settings: {f.name} must be {what}, got {v!r}")
            if kind is numbers.Real and not np.isfinite(v):
                raise ValueError(f"Settings: {f.name} must be finite, got {v!r}")

    @classmethod
    def paper(cls, **changes):
        """The method exactly as Chan et al. (2015) describe it (the reference).

        Uniform pixel weights in the point-source fit, raw-pixel scale factors, no merging
        of point sources that fall on one image; chi^2 of Eqs. (7)-(10) with an SIE.
        """
        return cls(**{**PAPER, **changes})

    def to_dict(self):
        return asdict(self)

    @classmethod
    def from_dict(cls, d):
        """Build from a mapping; unknown keys raise ``ValueError`` naming them.

        The key ``preset`` (``"default"`` or ``"paper"``) picks the values the others
        change: ``{"preset": "paper", "chi2_quad": 3}`` is ``Settings.paper(chi2_quad=3)``.
        """
        d = dict(d)
        preset = d.pop("preset", "default")
        if preset not in PRESETS:
            raise ValueError(f"Settings: preset must be one of {list(PRESETS)}, got {preset!r}")
        names = {f.name for f in fields(cls)}
        gone = removed_keys_message(d)
        if gone:
            raise ValueError(f"Settings: {gone}")
        unknown = set(d) - names
        if unknown:
            msg = f"Settings: unknown key(s) {sorted(unknown)}; known: {sorted(names)}"
            raise ValueError(msg)
        return cls.paper(**d) if preset == "paper" else cls(**d)

    def with_(self, **changes):
        """A copy with some values changed."""
        return replace(self, **changes)

    def digest(self):
        """Short SHA-256 of the settings (recorded with every catalogue)."""
        text = json.dumps(self.to_dict(), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


#: The values of :meth:`Settings.paper` that differ from the defaults.
PAPER = {
    "use_variance": False, "smooth_peaks": False, "merge_fwhm": 0.0, "image_plane": False,
    "tensor_restart": False, "centre_exclusion": 0.0, "outlier_ratio": 0.0,
    "quad_from_double": False, "recentre_fwhm": 0.0,
    "refit_below": 0.0, "max_extended": 0.0, "max_flux_excess": 0.0,
    "flux_at_model": False, "flux_pair_fwhm": 0.0, "flux_sigma": 0.0,
    "lens_templates": "off", "min_snr": 0.0, "double_min_snr": 0.0, "theta_e_min_fwhm": 0.0,
    "centroid_start": "peak", "max_peak_offset": 0.0, "quad_over_double": False,
    "double_model": "sis", "two_colour": False, "light_limit": 0.0,
}

#: Fields that were removed, with why (so an old configuration fails saying so).
REMOVED = {k: ("was removed on 2026-12-18 with the other-case retry (it made more false "
               "quads than true ones on the study mocks and saved no survey lens: "
               "docs/study.md); delete the key")
           for k in ("other_case", "other_case_kinds", "other_case_above")}
REMOVED.update({k: ("was removed on 2026-12-18 with the fifth-source veto (on 1,920 study "
                    "mocks of two seeds never tuned on it rejected 20 true quads for 6 false "
                    "ones, and changed no lens of six survey releases: docs/steps.md); "
                    "delete the key")
                for k in ("max_fifth", "fifth_min_snr")})

#: Names accepted by :meth:`Settings.from_dict`'s ``preset`` key.
PRESETS = ("default", "paper")

#: Allowed values of the fields that take a name.
CHOICES = {
    "chi2_kind": ("paper", "tensor"),
    "quad_model": ("sie", "sie_shear"),
    "double_model": ("sis", "sie"),
    "lens_templates": ("off", "best", "always"),
    "centroid_start": ("centre", "peak"),
}

_POS, _NONNEG, _UNIT_OPEN = (0, None, False, True), (0, None, True, True), (0, 1, False, False)

#: The range of every number: ``(low, high, low included, high included)``, None for no
#: bound.  A limit of 0 that "disables" a check is inside its range.
RANGES = {
    "chi2_quad": _POS, "chi2_double": _POS, "sigma_image": _POS, "sigma_center": _POS,
    "double_e_sigma": _POS, "q_min": _UNIT_OPEN, "image_plane_below": _POS,
    "flux_sigma": _NONNEG, "flux_pair_fwhm": _NONNEG, "gamma_max": (0, 1, True, False),
    "double_ratio": (0, 1, False, True), "double_angle": (0, 180, True, True),
    "n_sources": (2, None, True, True), "merge_fwhm": _NONNEG, "centre_exclusion": _NONNEG,
    "outlier_ratio": _NONNEG, "recentre_fwhm": _NONNEG, "refit_below": _NONNEG,
    "max_extended": _NONNEG, "max_flux_excess": _NONNEG,
    "min_snr": _NONNEG, "double_min_snr": _NONNEG, "theta_e_min_fwhm": _NONNEG,
    "centroid_radius": _POS, "max_peak_offset": _NONNEG, "light_limit": _NONNEG,
    "max_bad_fraction": (0, 1, True, False), "kernel_ratio_level": _UNIT_OPEN,
    "kernel_gauss_level": _UNIT_OPEN,
}

#: The stage of the method each field belongs to, in the order they run.
GROUPS = {
    "input": ("max_bad_fraction",),
    "PSF matching (Section 2.1)": ("kernel_ratio_level", "kernel_gauss_level"),
    "colour separation (Section 2.2)": (
        "smooth_peaks", "two_colour", "centroid_radius", "centroid_start"),
    "point sources and the quad/double rule (Section 2.3)": (
        "n_sources", "use_variance", "merge_fwhm", "lens_templates", "centre_exclusion",
        "outlier_ratio", "double_ratio", "double_angle", "quad_from_double", "recentre_fwhm"),
    "lens model (Section 2.4)": (
        "sigma_image", "sigma_center", "chi2_kind", "quad_model", "double_model",
        "double_e_sigma", "q_min", "gamma_max", "image_plane", "image_plane_below",
        "tensor_restart", "refit_below", "flux_sigma", "flux_at_model", "flux_pair_fwhm"),
    "checks beyond the paper": (
        "max_extended", "max_flux_excess", "min_snr", "double_min_snr",
        "theta_e_min_fwhm", "max_peak_offset", "light_limit"),
    "decision (Section 4) and the Case 3/4 retry": (
        "chi2_quad", "chi2_double", "retry", "quad_over_double", "retry_all"),
}


def removed_keys_message(d):
    """Why each key of the mapping ``d`` that was a setting and is no more was removed
    (:data:`REMOVED`), one clause per key; "" when there is none."""
    gone = sorted(set(d) & set(REMOVED)) if isinstance(d, dict) else []
    return "; ".join(f"{k!r} {REMOVED[k]}" for k in gone)


def _in_range(v, bounds):
    lo, hi, lo_in, hi_in = bounds
    return ((lo is None or v > lo or (lo_in and v == lo))
            and (hi is None or v < hi or (hi_in and v == hi)))


def _range_text(bounds):
    lo, hi, lo_in, hi_in = bounds
    if hi is None:
        return f"{'>=' if lo_in else '>'} {lo}"
    return f"in {'[' if lo_in else '('}{lo}, {hi}{']' if hi_in else ')'}"


def _field_docs():
    """Each field's description, from the Attributes section of :class:`Settings`."""
    import re

    doc = Settings.__doc__.split("Attributes\n    ----------\n", 1)[1]
    out, names = {}, []
    for line in doc.splitlines():
        m = re.match(r"^    ([a-z_0-9, ]+) : ", line)
        if m:
            names = [n.strip() for n in m.group(1).split(",")]
            for n in names:
                out[n] = ""
        elif line.startswith("        ") and names:
            for n in names:
                out[n] = (out[n] + " " + line.strip()).strip()
        elif line.strip():
            names = []
    return out


def config_schema():
    """The JSON schema of a workflow's ``classify:`` block, made from :class:`Settings`.

    Every field with its type, range or choices, stage and description (default and
    paper values in the text: a schema default would be written into the config and
    override ``preset``), ``preset``, and no other key.

    Returns
    -------
    dict
        A JSON schema (draft 2020-12) of an object.
    """
    docs, default, paper = _field_docs(), Settings(), Settings.paper()
    kinds = {"float": "number", "int": "integer", "bool": "boolean", "str": "string"}
    types = {f.name: kinds[str(f.type)] for f in fields(Settings)}
    props = {"preset": {"enum": list(PRESETS), "description": (
        "The values the other keys change: default (the recommended method) or paper "
        "(Chan et al. 2015 as published).")}}
    for group, names in GROUPS.items():
        for name in names:
            p = {"type": types[name]}
            if name in CHOICES:
                p["enum"] = list(CHOICES[name])
            if name in RANGES:
                lo, hi, lo_in, hi_in = RANGES[name]
                p["minimum" if lo_in else "exclusiveMinimum"] = lo
                if hi is not None:
                    p["maximum" if hi_in else "exclusiveMaximum"] = hi
            p["description"] = (f"[{group}] {docs[name]} Default {getattr(default, name)!r}, "
                                f"paper {getattr(paper, name)!r}.")
            props[name] = p
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "description": (
        "Settings of the classification (chitah.method.settings.Settings; generated by "
        "`python -m chitah.method.settings`, do not edit)."), "type": "object",
        "additionalProperties": False, "properties": props}


def schema_yaml():
    """The text of ``workflow/schemas/classify.schema.yaml``: :func:`config_schema` as YAML,
    every description a quoted string (a reader, or a YAML tool less careful than
    PyYAML, never ends one at a comma, a colon or a ``#``; folded lines stay one string).

    Returns
    -------
    str
    """
    import yaml

    class Quoted(str):
        pass

    class Dumper(yaml.SafeDumper):
        pass

    Dumper.add_representer(Quoted, lambda d, s: d.represent_scalar(
        "tag:yaml.org,2002:str", str(s), style="'"))

    def quote(o):
        if isinstance(o, dict):
            return {k: Quoted(v) if k == "description" else quote(v) for k, v in o.items()}
        return [quote(v) for v in o] if isinstance(o, list) else o

    return ("# Generated from chitah.method.settings.Settings by "
            "`python -m chitah.method.settings`: do not edit.\n"
            "# The classify: block of config.yaml (config.schema.yaml refers to it).\n"
            + yaml.dump(quote(config_schema()), Dumper=Dumper, sort_keys=False, width=100,
                        allow_unicode=True))


if __name__ == "__main__":  # write the workflow's schema of the classify: block
    import sys

    sys.stdout.write(schema_yaml())
