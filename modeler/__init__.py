"""mimic modeler: expression models and characters from curated data."""
