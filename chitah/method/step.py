"""The one interface of every part of the classification beyond the paper.

Each such part is a class, as every mass profile of lenstronomy is: the
:class:`~chitah.method.settings.Settings` fields it reads (its switch first: the paper's
value of that field turns it off, so :meth:`Settings.paper` runs the paper's stages only),
the catalogue flag it sets on an attempt it produced (:data:`chitah.columns.FLAGS`) and the
catalogue columns it owns.  What it does depends on where it runs:

- :mod:`chitah.method.checks`: the checks that reject a potential lens or record a
  measurement (:class:`~chitah.method.checks.Check`);
- :mod:`chitah.method.alternatives`: the steps that propose other point sources for a
  potential lens (refits, a double's sources as a quad) or run the image stage again
  (templates), the better attempt kept;
- :mod:`chitah.method.lensstage`: the steps of the lens stage (image-plane refinement,
  the tensor restart, the flux term, the refit at the model's images).

:data:`chitah.method.classify.STEPS` lists them all in the order they run.
"""

from __future__ import annotations

__all__ = ["Step"]


class Step:
    """The interface (and the defaults) of a step beyond the paper.

    Attributes
    ----------
    settings : tuple of str
        The :class:`~chitah.method.settings.Settings` fields it reads, its switch first.
    flag : str or None
        The :data:`chitah.columns.FLAGS` name an attempt it produced carries.
    columns : tuple of str
        The catalogue columns (:data:`chitah.columns.COLUMNS`) it fills.
    """

    settings: tuple = ()
    flag: str | None = None
    columns: tuple = ()

    @property
    def name(self):
        """The class name (str)."""
        return type(self).__name__

    def enabled(self, settings):
        """Whether it runs: its switch (the first setting) is on (a positive number,
        true, or a name other than "off")."""
        v = getattr(settings, self.settings[0])
        if isinstance(v, str):
            return v != "off"
        return bool(v > 0) if not isinstance(v, bool) else v

    def __repr__(self):
        return f"{self.name}()"
