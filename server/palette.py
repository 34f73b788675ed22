"""The one set of colours of the server's figures and the dashboard (web/js/palette.js holds
the same list; tests/test_palette.py keeps them equal).

Categorical: CPGs, conditions, series in this order. STANCE fills the gait diagrams,
BEFORE/AFTER are an uncompensated and a compensated walk.
"""

PALETTE = ("#2563eb", "#e4572e", "#17a673", "#a24bd1", "#d4a017", "#1aa3c0", "#6a7483")
STANCE = "#3b6fd8"
BEFORE = "#dc2626"
AFTER = "#16a34a"
