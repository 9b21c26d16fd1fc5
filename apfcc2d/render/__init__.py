"""Drawing frames, encoding video and plotting: reads recorded state, never the engine."""
