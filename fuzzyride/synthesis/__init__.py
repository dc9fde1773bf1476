"""Pure math, no simulation: linear model, GH2 LMIs, designs."""
