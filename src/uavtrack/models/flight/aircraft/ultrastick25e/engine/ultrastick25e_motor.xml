<?xml version="1.0"?>
<!--
  Electric motor of the uavtrack Ultrastick 25e model: JSBSim's electric engine, whose shaft power is
  the throttle position times the rated power; the aircraft's channel "Motor" feeds it
  throttle^2.5 (limited to constant torque below 3000 rpm). The rating is ours, sized with the
  propeller so that level flight at 17 m/s needs a throttle near UMN's 0.569
  (docs/theory/ultrastick-model.md, data provenance), level flight holds up to 25 m/s, and the static
  thrust at full throttle (about 15 N) gives a take-off roll specific force well above 0.32 g.
-->
<electric_engine name="ultrastick25e_motor">
  <power unit="WATTS"> 300.0 </power>
</electric_engine>
