"""The scene families, one module each; :mod:`services.scenes.registry` holds them by name."""
