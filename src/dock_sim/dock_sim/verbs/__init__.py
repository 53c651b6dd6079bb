"""The `dock-sim` verbs: each module parses its arguments and delegates to the library."""
