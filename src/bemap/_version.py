"""bemap's version, for the package and its records (the face-set cache key, --version)."""

__version__ = "0.1.0"
