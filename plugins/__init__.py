"""Built-in Ariadne plugins, each registered through the ``ariadne`` entry-point group."""
