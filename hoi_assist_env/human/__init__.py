"""The scripted human: subjects and habits, activity scripts, motion synthesis, the avatar driver."""
