"""Files runs write: the in-situ series and row profile, trajectory dumps, and JSON records written atomically."""
