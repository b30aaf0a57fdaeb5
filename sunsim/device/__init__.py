"""Virtual Chum digital sun sensor."""
