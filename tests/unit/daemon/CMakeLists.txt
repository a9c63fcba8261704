# tests/unit/daemon: tests (filled in by their issue)
