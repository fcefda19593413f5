"""CLI sub-commands, one module per area (aircraft, design, link, cards...)."""
