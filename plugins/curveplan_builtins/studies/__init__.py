"""Study files shipped with curveplan (data, not a plugin): ``paper.toml`` and ``paper-polynomial.toml``, the
experiments ``curveplan paper`` runs (docs/paper.md). Copy one to start a study of your own (docs/studies.md)."""
