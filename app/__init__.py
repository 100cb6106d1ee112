"""RECS Explorer dashboard: a viser server around :mod:`recs_model`.

The app holds no physics: it turns widget values into :class:`recs_model.Parameters`,
calls :func:`recs_model.compare_cases`, and draws what comes back.

Modules: :mod:`.config` (hosting limits), :mod:`.controls` (widgets from the parameter
metadata), :mod:`.worker` (latest-value-wins recompute thread), :mod:`.playback`
(clock and frame thread), :mod:`.scene` (road and vehicles), :mod:`.views` (table and
plots), :mod:`.session` (one browser session), :mod:`.server` (``serve()``).
"""
