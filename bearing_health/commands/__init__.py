"""`bearing-health` subcommands, one module each (found by bearing_health.cli)."""
