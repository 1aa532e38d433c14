"""The bag commands: ``score`` (a bag's RMS, timing and completeness) and ``recover``."""
