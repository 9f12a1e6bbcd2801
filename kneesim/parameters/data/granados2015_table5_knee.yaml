# kneesim parameter set "granados2015_table5": the thesis's Table 5 ligament insertions on
# the lenhart2015 articular profiles (the default knee of kneesim up to version 0.1).
# Finding: the Table 5 femoral insertions lie anterior and distal of the flexion axis of the
# lenhart2015 profiles, so flexion stretches fibres whose slack lengths are set at full
# extension; seated at 90 degrees with no muscle force this knee holds ACLpos 655 N, MCLant
# 251 N and PCLant 176 N against 1.05 kN of tibio-femoral contact (a real seated knee
# carries the ~25 N of the leg's weight). Kept to reproduce earlier results; see
# docs/parameter-sets.md. The default set is "lenhart2015" (lenhart2015_knee.yaml).
# Units are in every key's suffix (SI: m, kg, s, N, rad). Every value cites its source or
# says it was calibrated (and against which target of the calibration, see docs/calibration.md).
# Frames: each bone's local frame is the thesis's Table 5 knee frame at full extension
# (+x anterior, +y proximal, origin at the knee; femur and tibia frames coincide there).
name: granados2015_table5
description: >-
  Right knee in the sagittal plane: Granados (2015) Table 5 ligament insertions,
  OpenSim-JAM lenhart2015 articular profiles, Blankevoort-type ligament constants,
  Winter (Dempster) segment inertias for a stated body, calibrated cartilage stiffness.
bone_profiles: bone_profiles.yaml

gravity_m_per_s2: 9.80665   # standard gravity (ISO 80000-3)

body:
  # The subject the segments are scaled from. Height: 1.75 m (ESTIMATE, a typical adult
  # height). Mass: CALIBRATED so that the static ankle reaction of the seated equilibrium is
  # 78.5 N (target C1, Granados 2015 section 5.4); see docs/calibration.md.
  height_m: 1.75
  mass_kg: 60.3

segments:
  # Winter, Biomechanics and Motor Control of Human Movement (4th ed., 2009), Table 4.1
  # (Dempster's data), as tabulated in BMClab/BMC data/BSP_DempsterWinter.txt:
  #   thigh (GTR-KJC): mass 0.100 M, CoM 0.433 L from proximal end, Rg 0.323 L about CoM;
  #   foot + leg (KJC-MMAL): mass 0.061 M, CoM 0.606 L from knee, Rg 0.416 L about CoM.
  # Segment lengths as fractions of height: thigh 0.245 H, leg (knee-ankle) 0.246 H
  # (Winter 2009, Fig. 4.1, after Drillis and Contini 1966).
  femur:
    mass_fraction: 0.100
    length_fraction_of_height: 0.245
    com_fraction_from_proximal: 0.433
    radius_of_gyration_fraction: 0.323
  tibia:
    mass_fraction: 0.061
    length_fraction_of_height: 0.246
    com_fraction_from_proximal: 0.606
    radius_of_gyration_fraction: 0.416
  # Knee joint centre in the Table 5 frame: midpoint of the femoral LCL and MCLant
  # insertions of Table 5 (the epicondyles; the transepicondylar midpoint is the usual
  # knee-centre landmark, Wu et al. 2002 ISB recommendation). The long axes of femur
  # (knee->hip) and tibia (knee->ankle) are taken along +y and -y of the Table 5 frame.
  knee_centre_m: [-0.0195, 0.030]

ligaments:
  # Insertions: Granados (2015) Table 5 [m] (attributed there to Blankevoort, Huiskes and
  # de Lange 1991). Law: thesis Eqs. 35-37 with eps0 from slope continuity (k_l = 4 k_q eps0 L0),
  # written from the Blankevoort (1991) constants: k_q = k / (4 eps_l L0^2), k_l = k / L0,
  # eps0 = eps_l. eps_l = 0.03 (transition strain 0.06, Blankevoort and Huiskes 1991, as in
  # OpenSim Blankevoort1991Ligament). Slack length L0 = L_ref / (1 + reference_strain),
  # L_ref = fibre length at full extension (frames coincident).
  # stiffness_n: Blankevoort-type linear stiffness k [N per unit strain]:
  #   ACL: CALIBRATED to 3000 N per fibre against C2-C4 within the published spread: J Exp
  #   Orthop 2022 (doi 10.1186/s40634-022-00490-y, Table 2: aACL, pACL 5000 N), lenhart2015
  #   (ACLam, ACLpl 4920 N), Orozco et al. 2018 Sci Rep 8:2323 (whole ACL 201 N/mm x L0 ~
  #   30 mm = 6000 N, i.e. 3000 N per bundle);
  #   others: AnyBody AMMR KneeSimulator Ligament_Properties.any (after Blankevoort et al.
  #   1991 and Marra et al. 2015).
  # reference_strain: AMMR KneeSimulator Ligament_Properties.any (same sources).
  # Bundle mapping (thesis fibre <- published bundle) is a kneesim choice, see docs/parameter-sets.md.
  transition_strain_eps0: 0.03
  fibres:
    ACLant:   {femur_m: [-0.020, 0.028], tibia_m: [-0.001,  0.007], stiffness_n: 3000, reference_strain:  0.06,  bundle: aACL}
    ACLpos:   {femur_m: [-0.019, 0.018], tibia_m: [-0.007,  0.009], stiffness_n: 3000, reference_strain:  0.10,  bundle: pACL}
    PCLant:   {femur_m: [-0.018, 0.018], tibia_m: [-0.038, -0.000], stiffness_n: 4500, reference_strain: -0.24,  bundle: aPCL}
    PCLpos:   {femur_m: [-0.021, 0.024], tibia_m: [-0.038, -0.006], stiffness_n: 1500, reference_strain: -0.03,  bundle: pPCL}
    LCL:      {femur_m: [-0.027, 0.030], tibia_m: [-0.011, -0.050], stiffness_n: 4000, reference_strain:  0.056, bundle: LCL}
    MCLant:   {femur_m: [-0.012, 0.030], tibia_m: [ 0.004, -0.040], stiffness_n: 2750, reference_strain:  0.04,  bundle: aMCL}
    MCLdeep:  {femur_m: [-0.019, 0.027], tibia_m: [-0.004, -0.010], stiffness_n: 2000, reference_strain: -0.11,  bundle: "aCM+pCM (stiffness summed, reference strain averaged)"}
    MCLoblq:  {femur_m: [-0.022, 0.030], tibia_m: [-0.034, -0.011], stiffness_n: 2500, reference_strain:  0.03,  bundle: pMCL}
    PSCAPmed: {femur_m: [-0.029, 0.025], tibia_m: [-0.028, -0.036], stiffness_n: 2500, reference_strain:  0.077, bundle: Mcap}
    PSCAPlat: {femur_m: [-0.044, 0.030], tibia_m: [-0.029, -0.021], stiffness_n: 2500, reference_strain:  0.064, bundle: Lcap}

viscoelastic:
  # Strain-rate factor alpha(r) = C0 + C1 r + C2 r^2 + C3 r^3 (thesis Eq. 41), fitted with the
  # thesis's regression (Eqs. 40-41, least squares over 6 rates, reference 0.01 1/s, residual
  # RMS 0.023) by `kneesim fit-viscoelastic acl_rate_curves.csv`. The curves are generated by
  # kneesim.parameters.generate_rate_curves from the human-ACL exponential hyperelastic model
  # with a two-term Prony series of the Ansys Mechanical APDL Technology Showcase, Example 32
  # (2024 R2; elastic constants attributed there to Pena et al.), in Fung's quasi-linear
  # viscoelastic reduction; see that file's header. `make viscoelastic-coefficients`
  # regenerates both. The cubic is held at the range ends outside [0.01, 0.5] 1/s.
  # Applied to every fibre (the thesis used fibre-specific data; only ACL data with
  # constants were available).
  coefficients: [0.9771725414168598, 5.904847407159902, -22.298888571581145, 25.63446667508197]
  strain_rate_min_per_s: 0.01
  strain_rate_max_per_s: 0.5
  source: "acl_rate_curves.csv (Ansys MAPDL Technology Showcase Ex. 32 human ACL, QLV), Eqs. 40-41 fit"

contact:
  tibiofemoral:
    # F = k A (thesis section 3.5 / 4.8). CALIBRATED against targets C2-C4 within the
    # 0.6e8-4e8 N/m^2 range derived from the lenhart2015 cartilage (E = 5 MPa, nu = 0.45,
    # h = 3-6 mm, width 20-60 mm), see docs/calibration.md.
    stiffness_n_per_m2: 0.6e8
    # Damping: elastic-foundation Hunt-Crossley line load k delta (1 + beta d(delta)/dt),
    # i.e. a force k beta A v_n and a couple -k beta J omega_rel (docs/model.md "Gentle start and
    # contact damping") [s/m]; 0 = the thesis's undamped contact.
    damping_s_per_m: 0.0
  patellofemoral:
    # Patella (curve `patella`) on the femoral trochlea (curve `femur_trochlea`), same law.
    # Granados (2015) section 6.2 assumes the patello-femoral cartilage has the same stiffness
    # as the tibio-femoral one; both values equal the tibiofemoral ones above.
    stiffness_n_per_m2: 0.6e8
    damping_s_per_m: 0.0
  # Number of points per curve used only to bracket intersections (the overlap itself is
  # computed on the exact polynomials).
  coarse_points: 129

patella:
  # Third rigid body (knee extension, thesis chapter VI). Its anatomical frame is the Table 5
  # frame with the patella at the lenhart2015 default pf_r pose (full extension), the pose its
  # articular curve `patella` in bone_profiles.yaml was cut at.
  # Mass: lenhart2015.osim body patella_r, 0.39812 kg (OpenSim-JAM, jam-resources
  # bc766721, models/knee_healthy/lenhart2015).
  mass_kg: 0.398
  # Inertia: ESTIMATE, a uniform thin plate in the sagittal plane, I_G = m (h^2 + t^2) / 12
  # = 0.398 (0.040^2 + 0.020^2) / 12 = 6.63e-5 kg m^2. h = 40 mm: ESTIMATE of the
  # proximal-distal patellar length (the articular profile alone spans 29.6 mm in y, 47.9 ->
  # 18.3 mm; the bony poles extend beyond the cartilage; adult patellae are 40-50 mm long,
  # the lenhart subject is a small adult female). t = 20 mm: ESTIMATE of the
  # antero-posterior thickness (typical adult patella 20-25 mm).
  height_m: 0.040
  thickness_m: 0.020
  # CoM: ESTIMATE, plate centre = the median ridge at mid-height of the articular profile
  # (17.8, 32.8) mm moved t/2 = 10 mm anterior: (27.8, 33.0) mm.
  com_m: [0.0278, 0.0330]
  # Base (quadriceps tendon attachment) and apex (patellar tendon origin): ESTIMATE, the
  # plate's proximal and distal poles, CoM +- h/2 = 20 mm in y; the base at the anterior
  # half (x = 28 mm), the apex 3 mm posterior of the centre line (x = 25 mm), just distal
  # of the articular cartilage's distal end (23.2, 18.3) mm.
  base_m: [0.028, 0.053]
  apex_m: [0.025, 0.013]

patellar_tendon:
  # One fibre from the patellar apex to the tibial tuberosity (thesis 4.5.9), fibre law of
  # Eqs. 35-37 with eps0 = ligaments.transition_strain_eps0 (the Blankevoort1991Ligament
  # law lenhart2015 uses for its PT strands, transition strain 0.06).
  # Stiffness: lenhart2015.osim PT1-PT6, 6 strands x linear_stiffness 3000 N/strain =
  # 18000 N/strain (k_l = k / L0 = 389 N/mm; Orozco et al. 2018, Table 1: 545 N/mm).
  stiffness_n: 18000
  # Slack length: midpoint of the lenhart2015 PT strand slack lengths 40.65 (PT4) - 51.88
  # (PT3) mm = 46.3 mm (one-strand equivalent: ESTIMATE).
  slack_length_m: 0.0463
  # Tibial tuberosity: ESTIMATE, placed 15 mm anterior of the Table 5 origin (the anterior
  # tibial plateau edge is at x = 0.1 mm, the tuberosity is an anterior prominence) and as
  # far below the apex that the tendon is just taut (length = slack length, 46.3 mm) at the
  # reference (full-extension) pose: y = 0.013 - sqrt(0.0463^2 - 0.010^2) = -0.0322 m,
  # 35 mm below the plateau.
  tibia_m: [0.015, -0.0322]
  # Strain-rate factor: that of the PCL anterior fibre (thesis 4.5.9 and 6.2: "similar
  # viscoelastic properties to PCL anterior, the stiffest ligament in the model").
  viscoelastic_like: PCLant

quadriceps:
  # Line of action of the quadriceps resultant: from the patellar base towards this femoral
  # point. ESTIMATE: 30 mm anterior of the Table 5 origin, 200 mm up the femoral shaft (the
  # vasti and rectus femoris run along the anterior thigh, nearly parallel to the femur's
  # long axis; at full extension the line from the base (28, 53) mm is then 0.8 deg from it).
  origin_femur_m: [0.030, 0.200]
  # Wrap surface (thesis 4.5.10): the circle fitted (Kasa least squares) to the femoral
  # trochlea profile over u in [0.4, 0.9], the anterior-distal trochlea into the notch: centre
  # (-1.3, 32.5) mm, radius 19.2 mm, profile within 0.16 mm of the circle there.
  wrap_curve: femur_trochlea
  wrap_curve_u: [0.4, 0.9]
  # Default force table (knee flexion [deg], force [N]); its derivation is in its header.
  force_table: quadriceps_force.csv
