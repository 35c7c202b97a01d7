"""Command laws as pure-JAX ``init``/``update`` pairs (no torch here)."""
