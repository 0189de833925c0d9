$schema: "https://json-schema.org/draft/2020-12/schema"
description: "Configuration of the chitah survey workflow."
type: object
additionalProperties: false
properties:
  releases:
    description: "Data releases to process, by name (letters, digits, underscore, dash); each name once (a name given twice in one config file is named at load: YAML would keep the last silently)."
    type: object
    minProperties: 1
    additionalProperties: false
    patternProperties:
      "^[A-Za-z0-9_-]+$":
        type: object
        description: "One data release."
        additionalProperties: false
        required: [path]
        properties:
          path:
            description: "Folder of tiles {tile}_{band}.fits (optional noise and mask extensions or sibling files)."
            type: string
          truth:
            description: "Optional truth table (ECSV/FITS with id, type, group, sep, expected_case, ra, dec) of injected objects: the summary then follows each to where it was lost."
            type: [string, "null"]
            default: null
          simulate:
            description: "Simulate the demo release into path when the folder does not exist."
            type: boolean
            default: false
          bands:
            description: "Names of the blue and red bands (file suffixes)."
            type: object
            additionalProperties: false
            properties:
              blue: {type: string, pattern: "^[A-Za-z0-9]+$", default: g, description: "Blue band (quasar-light side; letters and digits, the file suffix)."}
              red: {type: string, pattern: "^[A-Za-z0-9]+$", default: z, description: "Red band (lens-light side; detection band). Must differ from blue (checked at load, chitah.steps.config)."}
            default: {blue: g, red: z}
          zeropoint:
            description: "AB zero point per band (used for preselection magnitudes)."
            type: object
            additionalProperties: {type: number, minimum: 0, maximum: 40}
            default: {}
          tiles:
            description: "Tiles to process; default every tile with all bands in path. Tile names (from the file names {tile}_{band}.fits) may hold letters, digits, '_', '+', '-' only (chitah.io.tiles.TILE_NAME_PATTERN): others are named at load."
            type: array
            items: {type: string, minLength: 1}
          catalogue:
            description: "Optional survey catalogue per tile, a pattern with {tile} (FITS/ECSV with ra, dec, mag, colour, fwhm); default detection."
            type: [string, "null"]
            default: null
          psf_files:
            description: "User PSFs per band instead of field stars, patterns with {tile} (FITS stamp or PSFEx model)."
            type: [object, "null"]
            additionalProperties: {type: string}
            default: null
  demo:
    description: "The simulated demo release (chitah.sim.demo.DemoConfig)."
    type: object
    additionalProperties: false
    default: {}
    properties:
      n_tiles: {type: integer, minimum: 1, maximum: 64, default: 4, description: "Number of tiles, on a near-square grid."}
      size: {type: integer, minimum: 200, maximum: 10000, default: 1500, description: "Tile side (pixels)."}
      overlap: {type: integer, minimum: 0, maximum: 2000, default: 100, description: "Pixels shared by neighbouring tiles (less than half the tile side)."}
      n_quads: {type: integer, minimum: 0, maximum: 200, default: 6, description: "Injected quads per tile."}
      n_doubles: {type: integer, minimum: 0, maximum: 200, default: 6, description: "Injected doubles per tile."}
      n_duds: {type: integer, minimum: 0, maximum: 200, default: 8, description: "Injected non-lens look-alikes per tile."}
      galaxy_density: {type: number, minimum: 0, maximum: 1000000, default: 90000.0, description: "Field galaxies per deg^2 (z 17-24.5; chitah.sim.field)."}
      star_density: {type: number, minimum: 0, maximum: 1000000, default: 5000.0, description: "Field stars per deg^2 (z 14-24)."}
      saturation: {type: number, exclusiveMinimum: 0, default: 10000.0, description: "Saturation level (counts per pixel; saturated pixels are flagged in MASK)."}
      seed: {type: integer, minimum: 0, default: 1, description: "Seed of every random draw of the demo."}
  detect:
    description: "Source detection on the red band (chitah.survey.detect.detect_tile)."
    type: object
    additionalProperties: false
    default: {}
    properties:
      nsigma: {type: number, minimum: 1, maximum: 100, default: 3.0, description: "Threshold per smoothed pixel (sigma)."}
      npixels: {type: integer, minimum: 1, maximum: 1000, default: 8, description: "Minimum source area (pixels)."}
      background: {type: boolean, default: false, description: "Subtract a median sky per block (tiles not sky-subtracted)."}
      block: {type: integer, minimum: 128, maximum: 8192, default: 1024, description: "Block side for detection (pixels); memory scales with it, not with the tile."}
  preselect:
    description: "Cuts for potential lens galaxies (chitah.survey.preselect): magnitude of the object, then colour and extendedness of its galaxy after a two-colour decomposition."
    type: object
    additionalProperties: false
    default: {}
    properties:
      mag_min: {type: number, minimum: 0, maximum: 40, default: 16.0, description: "Brightest red-band magnitude of the whole object (galaxy and quasar); below mag_max (checked at load)."}
      mag_max: {type: number, minimum: 0, maximum: 40, default: 22.5, description: "Faintest red-band magnitude of the whole object."}
      colour_min: {type: number, minimum: -5, maximum: 10, default: 0.8, description: "Bluest blue - red colour (AB) of the galaxy, measured with a composite's blue point sources removed; below colour_max (checked at load). An object with light of two colours passes the colour cut whatever its colour (under a bright quad's images the galaxy's colour is not measured) and is then tried as Cases 1/2 only (with the classifier's two_colour gate, the default)."}
      colour_max: {type: number, minimum: -5, maximum: 10, default: 3.5, description: "Reddest colour of the galaxy."}
      spread_min: {type: number, minimum: -1, maximum: 1, default: 0.0015, description: "Least SPREAD_MODEL of the galaxy's red light (0 for point sources; extended galaxies above)."}
  psf:
    description: "PSF from field stars (chitah.survey.starpsf.build_psf)."
    type: object
    additionalProperties: false
    default: {}
    properties:
      size: {type: integer, minimum: 11, maximum: 101, default: 31, description: "PSF stamp side (odd, pixels; an even size is named at load)."}
      min_stars: {type: integer, minimum: 1, maximum: 1000, default: 5, description: "Fewer usable stars fails the tile (or uses the fallback)."}
      fallback_fwhm: {type: [number, "null"], minimum: 0.1, maximum: 10, default: null, description: "When a tile has too few stars (psf.min_stars): set, the tile goes on with a Moffat fitted to the stars it has, or with none a Gaussian of this FWHM (arcsec), with a warning in its psf log; null fails the tile instead."}
      method: {type: string, enum: [stack, epsf], default: stack, description: "stack: stars centred (photutils centroid_2dg), Fourier-shifted and median-stacked; epsf: photutils EPSFBuilder (needs some 20+ bright stars per tile to be accurate)."}
  tiles_per_job:
    description: "Tiles per job of the per-tile rules (detect, psf, preselect, cutouts, classify): the release's tiles in name order, in chunks of this many (chitah.steps.chunk). One job costs an interpreter's start-up (~1 s) and Snakemake ~3 ms to plan, so a survey wants tens of tiles per job (docs/scaling.md); a rerun still redoes only the tiles whose inputs or options changed. Chunks run in parallel, the tiles of one chunk one after the other: keep at least as many chunks as cores (or cluster jobs). 1: a job per tile."
    type: integer
    minimum: 1
    maximum: 100000
    default: 1
  cutouts:
    description: "Cutouts of the preselected objects."
    type: object
    additionalProperties: false
    default: {}
    properties:
      size: {type: [integer, "null"], minimum: 11, maximum: 201, default: null, description: "Cutout side (odd, red-band pixels; an even size is named at load). null: the odd number of pixels nearest 8 arcsec at the red tile's pixel scale (43 at 0.186\"/pixel, 47 at HSC's 0.168\", 31 at DES's 0.263\")."}
  classify:
    description: "Settings of the classification (chitah.method.settings.Settings), with `preset: default|paper`; every key, its stage, type, range and meaning in classify.schema.yaml. Unknown keys, wrong types and values out of range are rejected when the workflow is parsed, the key named."
    default: {}
    $ref: classify.schema.yaml
  validation:
    description: "The validation target (snakemake validate)."
    type: object
    additionalProperties: false
    default: {}
    properties:
      data: {type: string, default: ../shared/data, description: "Folder of the real validation data (lensed_quasars/, real_imaging/, real_lenses/): the project's shared data folder beside the clone, not part of this repository; tests that need it skip without it."}
  compare:
    description: "Pairs of release names whose catalogues are compared (new, lost, changed candidates): two different releases of `releases` (checked at load)."
    type: array
    default: []
    items:
      type: array
      minItems: 2
      maxItems: 2
      items: {type: string}
required: [releases]
