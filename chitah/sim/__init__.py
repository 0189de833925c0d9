"""Mocks: lensed quasars and look-alikes (:mod:`.simulate`, :mod:`.duds`), their images
(:mod:`.render`), a survey field (:mod:`.field`) and the demo release (:mod:`.demo`)."""
