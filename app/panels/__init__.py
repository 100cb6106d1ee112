"""The parts of a session's page: each panel is one module here (see :mod:`app.panels.base`)."""
