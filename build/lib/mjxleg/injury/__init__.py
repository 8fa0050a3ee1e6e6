"""injury."""
