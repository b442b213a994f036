"""Built-in mission leaf behaviours (registered through ``register_behaviours``)."""
