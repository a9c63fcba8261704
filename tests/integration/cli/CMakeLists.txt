# tests/integration/cli: tests (filled in by their issue)
