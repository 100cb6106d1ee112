"""What the dashboard knows of the browser's page: every viser-private Python name
(:mod:`app.page.viser_compat`), every JavaScript snippet and the DOM of viser, Mantine
and plotly it relies on (:mod:`app.page.selectors`, :mod:`app.page.scripts`), and the
one channel the page sends messages through (:mod:`app.page.messages`)."""
