"""Built-in benchmarks run by ``ariadne bench NAME``."""
