"""The ``ariadne`` command line."""
