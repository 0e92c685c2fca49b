"""Developer tools, not shipped in the wheel: ``make openapi`` and ``make docs``."""
