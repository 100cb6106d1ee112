"""RECS Explorer dashboard: a viser server on top of :mod:`recs_model` (``recs serve``)."""
