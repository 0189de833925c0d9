"""The method of Chan et al. (2015), Sections 2.1-2.4, and the checks beyond it.

PSF matching (:mod:`.matching`), the colour separation of Table 1 (:mod:`.separation`),
point sources (:mod:`.pointsources`), the lens centroid (:mod:`.centroid`), the quad/double
rule (:mod:`.configuration`), the lens stage (:mod:`.lensstage`, with the models of
:mod:`chitah.lensmodel`), the checks (:mod:`.checks`), their order (:mod:`.classify`, on
the records of :mod:`.attempt`) and every number they use (:mod:`.settings`).
"""
