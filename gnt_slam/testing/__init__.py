"""Test support (hypothesis strategies for fuzzing); a dev-only dependency."""
