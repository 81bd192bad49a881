"""The leaderboard: agents, protocols, scores and their statistics (docs/leaderboard.md)."""
