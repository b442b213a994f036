"""Real drive plugins: differential-drive bases on serial motor controllers."""
