"""CLI command modules, one per concern, each registering on :data:`hitl_study.cli.app`."""
