"""Physics components: pure functions over typed params, each returning its loss power."""
