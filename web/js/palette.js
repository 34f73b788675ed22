// The one set of colours of the dashboard and the server's figures (server/palette.py holds
// the same values; tests/test_palette.py keeps them equal). Categorical: CPGs, conditions,
// series in this order; STANCE fills the gait diagram, BEFORE/AFTER an uncompensated and a
// compensated walk.
export const PALETTE = ["#2563eb", "#e4572e", "#17a673", "#a24bd1", "#d4a017", "#1aa3c0", "#6a7483"];
export const STANCE = "#3b6fd8";
export const BEFORE = "#dc2626";
export const AFTER = "#16a34a";
