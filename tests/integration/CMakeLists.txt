# tests/integration: tests (filled in by their issue)
