# Closures as cmake/check_links.cmake reads them, with two forbidden links (the links test's control).
set(closure_egowam_serve "egowam_policy;egowam_train;egowam_model")
set(closure_egowam_eval "egowam_policy;egowam_run")
set(closure_egowam_policy "egowam_model")
set(closure_egowam_run "egowam_io;torch")
