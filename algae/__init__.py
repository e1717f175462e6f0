"""algae: reward learning from demonstrations with language-named features (ALGAE, CoRL 2024)."""

__version__ = "0.1.0"
