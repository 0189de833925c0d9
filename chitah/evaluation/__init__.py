"""How well it works: the mock study and its ROC curves, the real-lens validation, and
the diagnostic figures."""
