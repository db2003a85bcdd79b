"""Path planning on weighted grids (used by the RTILE baseline): an E*-style navigation
function with incremental replanning, trace extraction and path following."""
