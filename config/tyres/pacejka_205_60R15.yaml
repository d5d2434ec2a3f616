# MF coefficients of Pacejka, "Tyre and Vehicle Dynamics", Table A3.1: 205/60R15 91V, 2.2 bar
# (ISO signs; TYRES.md set B, as transcribed in GaijinEntertainment/DagorEngine tireForces2.cpp,
# FLAG there: not checked against the book). An overlay: give it after a car's params file,
#   vehicle_sim_maneuver ... --params config/limit_handling.yaml config/tyres/pacejka_205_60R15.yaml
# Magnitudes are used, so the ISO-sign PDY1/PKY1 < 0 work as printed (mu = |PDY1 + PDY2 dfz|).
# No PTY1/PTY2 in the transcription: the tyres.magic_formula.pty* defaults (set A) stay.
vehicle_sim:
  ros__parameters:
    tyres:
      magic_formula:
        fnomin: 4000.0
        unloaded_radius: 0.313
        pcy1: 1.193
        pdy1: -0.990
        pdy2: 0.145
        pey1: -1.003
        pey2: -0.537
        pky1: -14.95
        pky2: 2.130
        qbz1: 8.964
        qbz2: -1.106
        qbz3: -0.842
        qcz1: 1.180
        qdz1: 0.100
        qdz2: -0.001
        qez1: -1.609
        qez2: -0.359
        qez3: 0.0
        qez4: 0.174
