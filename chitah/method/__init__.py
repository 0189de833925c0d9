"""The method of Chan et al. (2015), Sections 2.1-2.4, and the steps beyond it.

PSF matching (:mod:`.matching`), the colour separation of Table 1 (:mod:`.separation`),
point sources (:mod:`.pointsources`), the lens centroid (:mod:`.centroid`), the quad/double
rule (:mod:`.quad_double`), the lens stage (:mod:`.lensstage`, with the models of
:mod:`chitah.lensmodel`), the decision between attempts (:mod:`.decision`), their order
(:mod:`.classify`, on the records of :mod:`.attempt`) and every number they use
(:mod:`.settings`).  Each step beyond the paper is one :class:`.step.Step`: the checks
(:mod:`.checks`), the alternatives (:mod:`.alternatives`) and the steps of the lens stage.
"""
