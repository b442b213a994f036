"""Layer II feature extractor plugins: ROCO and a line-extraction peer."""
