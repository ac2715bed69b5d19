"""PC-side tools: rig simulator, recordings, feature pipeline, SONFIN trainer, exporter, CLI."""
