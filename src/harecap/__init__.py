"""harecap: recursive LLM agents made cheaper by leaf-reflex rule grounding."""

__version__ = "0.1.0"
