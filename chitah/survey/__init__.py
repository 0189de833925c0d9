"""From survey tiles to cutouts: detection, the PSF from field stars, the two-colour
decomposition and preselection, cutouts, and the loss funnel."""
