"""The paper: its numbers (once), the reproduction of its example, the readings study."""
