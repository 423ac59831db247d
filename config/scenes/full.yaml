# The whole hand, every chamber and IMU, at the rates of nodes.yaml: what `osor up` runs without --scene.
description: the whole hand, every chamber and IMU, at the configured rates
