"""ctkit and MuJoCo: scenes (this branch); the lead merges the exports."""
