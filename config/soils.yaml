# slipctl soil presets for the Wong-Reece wheel-soil model with Ding's lug effect
# and slip-sinkage terms.
#
# Units: every number is SI except phi_deg.
#   k_c    [N/m^(n+1)]  Bekker cohesive modulus      (papers often quote kN/m^(n+1): x1e3)
#   k_phi  [N/m^(n+2)]  Bekker frictional modulus    (papers often quote kN/m^(n+2): x1e3)
#   n0, n1 [-]          sinkage exponent n = n0 + n1*s (n0 is the static/Bekker n)
#   c      [Pa]         cohesion                      (papers usually quote kPa: x1e3)
#   phi    [rad]        internal friction angle; phi_deg is the same angle in degrees
#   K      [m]          (longitudinal) shear deformation modulus (papers often quote mm or cm)
#   c1, c2 [-]          maximum-stress angle theta_m = (c1 + c2*s)*theta1
#   c3     [-]          leaving angle theta2 = -c3*theta1 (0 = no rebound)
#   Optional keys: K_y [m] lateral shear modulus; K_beta, K_y_beta [m/rad] slip-angle
#   slopes (K(beta) = K + K_beta*beta); other optional keys are documented in `notes`.
#
# `source`: where the numbers come from (full citation, table/page, and the stored copy
#   actually looked at, if any).
# `status`: one of
#   "verified"                                    - every number seen in the original source;
#   "secondary, not verified against the original"- numbers seen only in a third-party copy
#                                                   (code/docs citing the original), not in
#                                                   the original paper/book itself;
#   "recalled, not verified against the original" - from memory, not seen in any stored source;
#   "assumption: <why>"                           - chosen by us.
#   The set-level status is the weakest of its fields; `notes` says per field which values
#   are assumptions or come from elsewhere. Code must treat anything but "verified" as
#   uncertain.
#
# Field-level conventions used below when a set lacks a value:
#   n1 = 0.0  -> slip-sinkage disabled (no published n1 seen); identify from data.
#   c1 = 0.43, c2 = 0.32 -> classic Wong & Reece (1967) sand values for theta_m, widely used
#                as defaults (seen e.g. in https://github.com/melanz/wheel-soil README).
#   c3 = 0.0  -> no rebound at the rear (Wong-Reece rigid-wheel default).

soils:
  dry_sand_ding2015:
    label: "Dry sand (Ding et al. 2015, Table I)"
    k_c: 990.0            # N/m^(n+1)   (0.99 kN/m^(n+1))
    k_phi: 1528430.0      # N/m^(n+2)   (1528.43 kN/m^(n+2))
    n0: 1.1
    n1: 0.0
    c: 1040.0             # Pa          (1.04 kPa)
    phi: 0.488692         # rad
    phi_deg: 28.0         # deg
    K: 0.010              # m
    c1: 0.43
    c2: 0.32
    c3: 0.0
    source: >-
      Attributed to Ding, Gao, Deng et al. (2015), "Table I" (most likely L. Ding et al.,
      "Interaction mechanics model for rigid driving wheels of planetary rovers moving on
      sandy terrain with consideration of multiple physical effects", J. Field Robotics
      32(6):827-859, 2015, doi:10.1002/rob.21533). Seen only in the secondary copy
      github.com/unitsSpaceLab/robot4ws-gazebo-plugins, src/apply_single_wheel_terramechanic_model.cpp
      and src/apply_all_wheels_terramechanic_model.cpp (comment "from Ding et al. (2015), table I").
      The numbers equal Wong's LLL dry sand (see dry_sand_wong_lll).
    status: "secondary, not verified against the original"
    notes: >-
      n0, k_c, k_phi, c, phi: secondary copy of Ding 2015 Table I (identical to Wong's LLL
      dry sand, so probably reproduced from Wong). K = 10 mm: from the same secondary copy,
      but its comment gives a range "10 (firm) - 25 (loose sand) mm", so K was probably NOT
      in Table I - treat as assumption. n1 = 0: assumption (no value seen). c1 = 0.43,
      c2 = 0.32: assumption (Wong-Reece defaults). c3 = 0: assumption (no rebound).

  lunar_soil_ding2015:
    label: "Lunar soil (Ding et al. 2015, Table I)"
    k_c: 1400.0           # N/m^(n+1)   (1.4 kN/m^(n+1))
    k_phi: 820000.0       # N/m^(n+2)   (820 kN/m^(n+2))
    n0: 1.0
    n1: 0.0
    c: 170.0              # Pa          (0.17 kPa)
    phi: 0.610865         # rad
    phi_deg: 35.0         # deg
    K: 0.018              # m
    c1: 0.43
    c2: 0.32
    c3: 0.0
    source: >-
      Attributed to Ding et al. (2015), "Table I" (see dry_sand_ding2015 for the probable
      paper). Seen only in the secondary copy github.com/unitsSpaceLab/robot4ws-gazebo-plugins,
      src/apply_single_wheel_terramechanic_model.cpp ("Lunar_soil", "from Ding et al. (2015),
      table I"). The values are the classic Bekker lunar-soil set (n = 1, k_c = 1.4 kN/m^2,
      k_phi = 820 kN/m^3, c = 0.17 kPa, phi = 35 deg).
    status: "secondary, not verified against the original"
    notes: >-
      n0, k_c, k_phi, c, phi, K: secondary copy of Ding 2015 Table I; that copy annotates
      phi with a range 25-50 deg and c with 0.1-2.7 kPa (lunar-regolith ranges). K = 18 mm is
      consistent with the commonly quoted lunar-soil K = 1.78 cm (seen as a comment in another
      public script, not in an original). Whether Table I labels this "lunar soil" or "lunar
      soil simulant" could not be checked. n1 = 0, c1 = 0.43, c2 = 0.32, c3 = 0: assumptions.

  hit_lss1_ding2015:
    label: "HIT-LSS1 lunar soil simulant (Ding et al. 2015, Table I)"
    k_c: 15600.0          # N/m^(n+1)   (15.6 kN/m^(n+1))
    k_phi: 2407400.0      # N/m^(n+2)   (2407.4 kN/m^(n+2))
    n0: 1.1
    n1: 0.0
    c: 250.0              # Pa          (0.25 kPa)
    phi: 0.55676          # rad
    phi_deg: 31.9         # deg
    K: 0.010              # m
    c1: 0.43
    c2: 0.32
    c3: 0.0
    source: >-
      Attributed to Ding et al. (2015), "Table I" (see dry_sand_ding2015 for the probable
      paper); HIT-LSS1 is the Harbin Institute of Technology lunar soil simulant of Ding's
      single-wheel testbed (reportedly also used in Ding et al., J. Terramechanics 48, 2011). Seen only in the secondary copy
      github.com/unitsSpaceLab/robot4ws-gazebo-plugins, src/apply_single_wheel_terramechanic_model.cpp
      ("HIT-LSS1", "from Ding et al. (2015), table I").
    status: "secondary, not verified against the original"
    notes: >-
      k_c, k_phi, c, phi: secondary copy of Ding 2015 Table I. n0 = 1.10: same copy (it is
      the same n as that copy's dry sand, so check it first against the original). K = 10 mm:
      same copy, annotated with a range 9.7-13.1 mm, so the source probably gives a range or
      per-wheel values, not one K. n1 = 0: assumption - Ding's slip-sinkage model has n1 > 0
      for HIT-LSS1, but no value was found; identify it (e.g. from the Table 1 wheel tests)
      before relying on slip-sinkage. c1 = 0.43, c2 = 0.32, c3 = 0: assumptions (Wong-Reece
      defaults); in Ding's model these are wheel-soil-pair fits, none of which were found.

  clay_ding2015:
    label: "Clay (Ding et al. 2015, Table I) - optional extra"
    k_c: 13190.0          # N/m^(n+1)   (13.19 kN/m^(n+1))
    k_phi: 692150.0       # N/m^(n+2)   (692.15 kN/m^(n+2))
    n0: 0.5
    n1: 0.0
    c: 4140.0             # Pa          (4.14 kPa)
    phi: 0.226893         # rad
    phi_deg: 13.0         # deg
    K: 0.006              # m
    c1: 0.43
    c2: 0.32
    c3: 0.0
    source: >-
      Attributed to Ding et al. (2015), "Table I"; seen only in the secondary copy
      github.com/unitsSpaceLab/robot4ws-gazebo-plugins, src/apply_soil_terrain.cpp and
      src/apply_single_wheel_terramechanic_model.cpp ("Clay", "from Ding et al. (2015),
      table I"). Same numbers as Wong's "clayey soil (Thailand)" Bekker set.
    status: "secondary, not verified against the original"
    notes: >-
      n0, k_c, k_phi, c, phi, K: secondary copy. n1, c1, c2, c3: assumptions as above.
      Not a planetary soil; kept only for comparison runs.

  lunar_regolith_sim_ishigami2007:
    label: "Lunar regolith simulant (Ishigami et al. 2007, JFR)"
    k_c: 1370.0           # N/m^(n+1)   (1.37e3)
    k_phi: 814000.0       # N/m^(n+2)   (8.14e5)
    n0: 1.0
    n1: 0.0
    c: 800.0              # Pa          (0.8 kPa)
    phi: 0.649262         # rad
    phi_deg: 37.2         # deg
    K: 0.036              # m   K_x at slip angle beta = 0
    K_beta: 0.043         # m/rad  K_x(beta) = 0.036 + 0.043*beta
    K_y: 0.013            # m   K_y at beta = 0
    K_y_beta: 0.020       # m/rad  K_y(beta) = 0.013 + 0.020*beta
    c1: 0.40              # Ishigami a0
    c2: 0.15              # Ishigami a1
    c3: 0.95              # derived from sinkage ratio lambda = 0.9 (see notes)
    sinkage_ratio: 0.9    # Ishigami lambda: rear sinkage = lambda * front sinkage
    rho: 1600.0           # kg/m^3 soil density
    X_c_deg: 26.4         # deg, soil destructive angle (side-force / bulldozing model)
    source: >-
      G. Ishigami, A. Miwa, K. Nagatani, K. Yoshida, "Terramechanics-based model for steering
      maneuver of planetary exploration rovers on loose soil", J. Field Robotics 24(3):233-250,
      2007 (soil-parameter table of the single-wheel / rover experiments on lunar regolith
      simulant). The paper's first page is stored at
      https://dokumen.tips/documents/terramechanics-based-model-for-steering-ishigamipapersjfrishiga-terramechanics-based.html
      but its table could not be read there; the numbers were seen in public
      re-implementations "as described by Ishigami" (Python scripts, and
      github.com/mmbaxter484/Mars-Terrain-Simulator terramechanics_model.m), which agree.
    status: "secondary, not verified against the original"
    notes: >-
      c, phi, k_c, k_phi, n, K_x = 0.043*beta + 0.036, K_y = 0.020*beta + 0.013, a0 = 0.40,
      a1 = 0.15, rho = 1600, X_c = 26.4 deg, lambda = 0.9: all seen consistently in several
      secondary copies (one MATLAB copy simplifies K_y to a constant 0.02). beta (slip
      angle) is in rad in those copies; K = 0.036 and K_y = 0.013 are the beta = 0 values.
      Ishigami uses a constant n, so n1 = 0 is faithful, not an assumption. c1, c2 = a0, a1
      (same functional form theta_m = (a0 + a1*s)*theta_f). c3 = 0.95 is DERIVED, not
      published: Ishigami sets theta_r = -acos(1 - lambda*h/r) with h = r(1 - cos theta_f),
      which for theta_f in 0.2-0.6 rad gives theta_r/theta_f = 0.947-0.949 (small-angle
      limit sqrt(0.9) = 0.949); set c3 = 0 for the Wong-Reece no-rebound convention.
      The soil is described as Toyoura-sand-like regolith simulant.

  lunar_regolith_sim_ishigami2007_fig7cal:
    label: "Lunar regolith simulant (Ishigami et al. 2007), c3 calibrated to Fig. 7"
    k_c: 1370.0           # N/m^(n+1)
    k_phi: 814000.0       # N/m^(n+2)
    n0: 1.0
    n1: 0.0
    c: 800.0              # Pa
    phi: 0.649262         # rad
    phi_deg: 37.2         # deg
    K: 0.036              # m
    K_y: 0.013            # m
    c1: 0.40
    c2: 0.15
    c3: 0.61              # CALIBRATED (see notes)
    source: >-
      lunar_regolith_sim_ishigami2007 (same source and status) with c3 calibrated by
      slipctl.experiments.studies.calibrate.calibrate_c3: the quasi-static El-Dorado II (preset
      mass and geometry) at equal slip on a 9 deg slope slips s = 0.295, the paper's Fig. 7
      simulation value. Result 0.610 (test/test_calibrate.py re-derives it).
    status: "calibrated: c3 fitted to one published number (Fig. 7 equal slip)"
    notes: >-
      Every other value as lunar_regolith_sim_ishigami2007. c3 there (0.95) is itself
      derived, not published; it sets the rear contact arc and with it the compaction
      resistance (c3 = 0.95: s(DP = 0) = -0.01 on flat ground; c3 = 0.61: about 0.08).
      This is the soil of the El-Dorado II preset used by the simulator and experiments.

  dry_sand_wong_lll:
    label: "Dry sand, LLL (Wong, Theory of Ground Vehicles) - fallback"
    k_c: 990.0            # N/m^(n+1)   (0.99 kN/m^(n+1))
    k_phi: 1528430.0      # N/m^(n+2)   (1528.43 kN/m^(n+2))
    n0: 1.1
    n1: 0.0
    c: 1040.0             # Pa          (1.04 kPa)
    phi: 0.488692         # rad
    phi_deg: 28.0         # deg
    K: 0.025              # m
    c1: 0.43
    c2: 0.32
    c3: 0.0
    source: >-
      J. Y. Wong, Theory of Ground Vehicles (4th ed., Wiley, 2008), table of Bekker terrain
      values, "Dry sand (Land Locomotion Lab, LLL)". The book itself was not available; the
      values were seen in public code citing it: Project Chrono SCM demo parameters
      ("Dry Sand (LLL) parameters ... from Theory of Ground Vehicles, Wong et al., 2008":
      Kphi 1528.43e3, Kc 0.99e3, n 1.1, c 1.04e3, phi 28) and a Chrono test-rig loose-sand
      set (same values, K = 0.025 m).
    status: "secondary, not verified against the original"
    notes: >-
      n0, k_c, k_phi, c, phi: Wong LLL dry sand (several consistent secondary copies).
      K = 0.025 m: assumption - Wong's Bekker table has no K; 0.025 m is what the Chrono
      loose-sand example uses (another Chrono demo uses 0.02 m; 0.01 m is typical of firm
      sand). n1 = 0, c1 = 0.43, c2 = 0.32, c3 = 0: assumptions (Wong-Reece defaults).
