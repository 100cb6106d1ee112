"""The 3D view of a session: its one owner (:mod:`app.scene.stage`), the braking scene,
the drive cycle's, the road's layout and framing, and the playback clock."""
