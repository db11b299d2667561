"""The mission (docs/model.md section 7): slot positions, the TDO stop search with its
certified interval bounds (``tdo``) and the mission entry point (``run``)."""
