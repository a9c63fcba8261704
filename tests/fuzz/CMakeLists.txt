# tests/fuzz: tests (filled in by their issue)
