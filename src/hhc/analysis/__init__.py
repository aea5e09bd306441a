"""Analysis: modes, frequency responses with exact delay, stability, margins, limits."""
