"""The steps of the survey workflow, file in, file out: what ``workflow/scripts`` and
the ``chitah`` command call.

:mod:`~chitah.steps.tile` (demo release, detection, PSF, preselection, cutouts),
:mod:`~chitah.steps.classify` (a cutout stack's classification, streamed),
:mod:`~chitah.steps.release` (the release catalogue, summary, figures, exports,
comparisons) and :mod:`~chitah.steps.validation` (``chitah validate``).  Each reads its
inputs with :mod:`chitah.io`, calls the method, and writes atomically; the method
modules themselves touch no file.
"""
