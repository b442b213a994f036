"""Building devices on the network: door and elevator controllers speaking MQTT."""
