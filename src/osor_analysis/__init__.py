"""osor_analysis: what a recording of the hand says, computed from its MCAP file (no rclpy).

``recorded``: the hand's series read from a recording (only the channels an analysis needs);
``topics``: counts, rates and gaps per topic; ``curves``: pressure-angle curves with loading and
unloading branches, and the model's beside them; ``steps``: gesture step responses; ``tracking``:
pressures against setpoints; ``reestimate``: the estimator run offline on the recorded IMUs;
``report``: all of it as text, JSON and CSV; ``plots``: as PNG.
"""
