"""Layer III matchers."""
