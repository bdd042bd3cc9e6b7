<?xml version="1.0"?>
<!--
  Fixed-pitch two-blade propeller of the uavtrack Ultrastick 25e model (12 x 6 in class).

  All numbers are ours (no public source gives the Ultrastick's propeller data):
    diameter 12 in (0.3048 m); ixx 8.0e-4 kg m^2 (blade plus motor rotor, rounded up so that
    JSBSim's trim, which marches the rotor speed in 0.5 s steps, converges: rotor time constant
    about 0.6 s at cruise);
    C_THRUST(J) = 0.115 - 0.04 J - 0.2 J^2   (zero thrust at J = 0.665)
    C_POWER(J)  = 0.055 - 0.01 J - 0.07 J^2  (peak efficiency about 0.69 near J = 0.5)
  a generic shape for a thin electric propeller with pitch / diameter = 0.5, tabulated every 0.05 in J.
-->
<propeller name="ultrastick25e_prop">
  <ixx unit="KG*M2"> 8.0e-4 </ixx>
  <diameter unit="IN"> 12.0 </diameter>
  <numblades> 2 </numblades>
  <gearratio> 1.0 </gearratio>
  <constspeed> 0 </constspeed>

  <table name="C_THRUST" type="internal">
    <tableData>
        0.00    0.1150
        0.05    0.1125
        0.10    0.1090
        0.15    0.1045
        0.20    0.0990
        0.25    0.0925
        0.30    0.0850
        0.35    0.0765
        0.40    0.0670
        0.45    0.0565
        0.50    0.0450
        0.55    0.0325
        0.60    0.0190
        0.65    0.0045
        0.70   -0.0110
        0.75   -0.0275
        0.80   -0.0450
        0.85   -0.0635
        0.90   -0.0830
        0.95   -0.1035
        1.00   -0.1250
        1.05   -0.1475
        1.10   -0.1710
        1.15   -0.1955
        1.20   -0.2210
    </tableData>
  </table>

  <table name="C_POWER" type="internal">
    <tableData>
        0.00    0.0550
        0.05    0.0543
        0.10    0.0533
        0.15    0.0519
        0.20    0.0502
        0.25    0.0481
        0.30    0.0457
        0.35    0.0429
        0.40    0.0398
        0.45    0.0363
        0.50    0.0325
        0.55    0.0283
        0.60    0.0238
        0.65    0.0189
        0.70    0.0137
        0.75    0.0081
        0.80    0.0022
        0.85   -0.0041
        0.90   -0.0107
        0.95   -0.0177
        1.00   -0.0250
        1.05   -0.0327
        1.10   -0.0407
        1.15   -0.0491
        1.20   -0.0578
    </tableData>
  </table>
</propeller>
