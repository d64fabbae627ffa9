"""The scene: pydantic schema (:mod:`.schema`), geometric checks and :func:`~solver.scene.checks.parse_scene` (:mod:`.checks`), and the one exception for bad input (:mod:`.errors`)."""
