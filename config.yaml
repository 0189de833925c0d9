# chitah survey workflow: the default run (the embedded demo release).
# Every key is described, defaulted and bounded in workflow/schemas/config.schema.yaml.

releases:
  demo:
    path: resources/demo          # a folder of {tile}_{band}.fits; simulated when absent
    simulate: true                # make the demo release here when the folder is absent
    bands: {blue: g, red: z}
    zeropoint: {g: 30.0, z: 30.0}

demo:                              # the simulated release (chitah.sim.demo.DemoConfig)
  n_tiles: 4                       # overlapping tiles (100 px) on a 2 x 2 grid
  size: 1500
  n_quads: 6                       # injected per tile
  n_doubles: 6
  n_duds: 8                        # non-lens look-alikes
  star_density: 8000               # per deg^2 (z 14-24): enough PSF stars in 1500-px tiles
  seed: 1

tiles_per_job: 2                   # tiles per job of the per-tile rules; a survey: 20-100

detect:
  nsigma: 3.0
  npixels: 8

preselect:                         # potential lens galaxies (chitah.survey.preselect)
  mag_min: 16.0
  mag_max: 22.5
  colour_min: 0.8
  colour_max: 3.5
  spread_min: 0.0015

psf:
  size: 31
  min_stars: 5
  fallback_fwhm: null              # too few stars: set, a Moffat fitted to those there are
                                   # (none: a Gaussian of this FWHM, arcsec); null: fail

cutouts:
  size: null                       # pixels; null: 8" at the red tile's pixel scale (43 here)

classify:                          # chitah.method.settings.Settings fields, by stage, in
  preset: default                  # workflow/schemas/classify.schema.yaml; paper: as published
  chi2_quad: 4.0
  chi2_double: 1.0

compare: []                        # pairs of release names, e.g. [[dr1, dr2]]
