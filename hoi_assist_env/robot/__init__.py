"""The mobile YuMi: joint groups, home pose and servo commands (controller: later issues)."""
