"""The mission: bag recording, the orchestrator, and the analysis and replay of a recorded run."""
