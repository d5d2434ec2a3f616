# MF 5.2 coefficients of the MSC ADAMS example pac2002_235_60R16.tir (Copyright MSC Software;
# Chrono data/vehicle/hmmwv/pactest.tir; CommonRoad's tyre is a subset): TYRES.md set A, the
# tyres.magic_formula.* defaults, written out. An overlay: give it after a car's params file.
vehicle_sim:
  ros__parameters:
    tyres:
      magic_formula:
        fnomin: 4850.0
        unloaded_radius: 0.344
        pcy1: 1.3507
        pdy1: 1.0489
        pdy2: -0.18033
        pey1: -0.0074722
        pey2: -0.0063208
        pky1: -21.92
        pky2: 2.0012
        qbz1: 10.904
        qbz2: -1.8412
        qbz3: -0.52041
        qcz1: 1.2136
        qdz1: 0.093509
        qdz2: -0.0092183
        qez1: -1.5697
        qez2: 0.33394
        qez3: 0.0
        qez4: 0.26711
        pty1: 2.1439
        pty2: 1.9829
