# kneesim parameter set "lenhart2015": one consistent knee. Articular profiles, ligament
# insertions, stiffnesses and slack lengths all come from the same OpenSim-JAM lenhart2015
# knee (Lenhart, Kaiser, Smith and Thelen 2015, Ann Biomed Eng 43:2675; jam-resources
# commit bc766721, models/knee_healthy/lenhart2015, Apache-2.0), in the thesis's Table 5
# frame. The default knee of kneesim. Values marked CALIBRATED were tuned against the
# targets named next to them (docs/calibration.md); the rest cite their sources.
# Units are in every key's suffix (SI: m, kg, s, N, rad).
# Frames: each bone's local frame is the thesis's Table 5 knee frame at full extension
# (+x anterior, +y proximal, origin at the knee; femur and tibia frames coincide there).
name: lenhart2015
description: >-
  Right knee in the sagittal plane, one source: OpenSim-JAM lenhart2015 articular profiles
  and ligament strands (bundle means, stiffness summed, slack lengths at the strands'
  strains), Winter (Dempster) segment inertias for a stated body, calibrated cartilage
  stiffness.
bone_profiles: bone_profiles.yaml

gravity_m_per_s2: 9.80665   # standard gravity (ISO 80000-3)

body:
  # The subject the segments are scaled from. Height: 1.75 m (ESTIMATE, a typical adult
  # height). Mass: CALIBRATED so that the static ankle reaction of the seated equilibrium is
  # 78.5 N (target C1, Granados 2015 section 5.4); see docs/calibration.md.
  height_m: 1.75
  mass_kg: 76.5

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
  # Knee joint centre in the Table 5 frame: midpoint of the femoral LCL and MCLs insertions
  # of lenhart2015 (bundle means, the epicondyles; the transepicondylar midpoint is the
  # usual knee-centre landmark, Wu et al. 2002 ISB recommendation). The long axes of femur
  # (knee->hip) and tibia (knee->ankle) are taken along +y and -y of the Table 5 frame.
  knee_centre_m: [-0.0206, 0.0349]

ligaments:
  # Insertions, stiffness and reference strains: the lenhart2015 strands mapped onto the ten
  # fibres by kneesim.parameters.lenhart2015 (bundle -> fibre in `bundle`; insertions are
  # the bundle's mean strand end points projected on the sagittal plane; stiffness_n is the
  # sum of the strands' Blankevoort linear stiffnesses [N per unit strain]; reference_strain
  # is the mean of the strands' 3D strains at the default pose, full extension, so
  # L0 = L_2D / (1 + reference_strain) gives each fibre the strands' strain there; PFL,
  # mPFL, lPFL and every wrap surface are dropped). `python -m kneesim.parameters.lenhart2015`
  # prints these rows; tests/test_parameter_sets.py checks them against the CSV.
  # Law: thesis Eqs. 35-37 with eps0 from slope continuity (k_l = 4 k_q eps0 L0) from the
  # Blankevoort (1991) constants: k_q = k / (4 eps_l L0^2), k_l = k / L0, eps0 = eps_l.
  # eps_l = 0.03 (transition strain 0.06, Blankevoort and Huiskes 1991, as in OpenSim
  # Blankevoort1991Ligament and lenhart2015).
  transition_strain_eps0: 0.03
  # CALIBRATED reference strains, each within +-0.03 of the mapped value (the calibration
  # allowance), against the physiological targets (docs/calibration.md): ACLant -0.1117 ->
  # -0.0817 (P2 near-isometry, P3 rollback), ACLpos -0.0300 -> -0.0600 (P2: slack in
  # flexion), PCLant -0.0200 -> -0.0500 and PCLpos -0.0940 -> -0.0640 (P2: PCLpos the
  # tighter in extension). CALIBRATED insertion: MCLoblq's femoral end, 6.0 mm from the
  # projected lenhart2015 MCLp strands' mean (-0.02748, 0.01828) towards the posterior
  # oblique ligament's origin by the adductor tubercle after LaPrade et al. 2007 (J Bone
  # Joint Surg Am 89:2000; (-0.0289, 0.0404) in this frame, 22.1 mm away), against P2 (force
  # cap: the fibre slackens in flexion, as the posterior oblique ligament does) and P4b (the
  # PCL the primary restraint of the 90 deg drawer, the fibre the secondary one of the
  # PCL-torn knee). CALIBRATED insertions: ACLant's femoral end 0.5 mm posterior and 1.1 mm
  # distal of its ACLam strands' mean (-0.02113, 0.02872), its tibial end 1.0 mm proximal of
  # theirs (-0.00538, 0.00538), each coordinate within the span of the six strands' end
  # points (femur x -22.3..-19.9, y 27.5..30.2 mm; tibia x -9.2..-2.6, y 4.3..6.9 mm), against
  # P2 (near-isometry over 0-90 deg: strain range 0.057 -> 0.046, with ACLpos still slack in
  # flexion, drop 0.067). PCLant's femoral end 1.2 mm distal of its PCLal strands' mean
  # (-0.01658, 0.02326) and its tibial end 1.0 mm posterior and 3.2 mm proximal of theirs
  # (-0.03337, -0.00265); PCLpos's tibial end 1.2 mm distal of its PCLpm strands' mean
  # (-0.03616, -0.00542); each coordinate within the span of the five strands' end points
  # (PCLal femur y 21.8..25.6 mm, tibia x -35.2..-31.2, y -4.9..0.9 mm; PCLpm tibia y
  # -6.9..-3.1 mm), against P2 (PCLpos the tighter at full extension: strain -0.140 against
  # PCLant's -0.145, where the strands' means gave -0.145 against -0.125). Both
  # benchmarks/calibration/scan_insertions.py. Every other value of a row is the mapping's.
  fibres:
    ACLant:   {femur_m: [-0.021627, 0.027618], tibia_m: [-0.005378, 0.006383], stiffness_n: 4920, reference_strain: -0.0817, bundle: ACLam}
    ACLpos:   {femur_m: [-0.02340, 0.02419], tibia_m: [-0.00888, 0.00512], stiffness_n: 4920, reference_strain: -0.0600, bundle: ACLpl}
    PCLant:   {femur_m: [-0.016578, 0.022064], tibia_m: [-0.034374, 0.000552], stiffness_n: 4500, reference_strain: -0.0500, bundle: PCLal}
    PCLpos:   {femur_m: [-0.01712, 0.01939], tibia_m: [-0.036158, -0.006622], stiffness_n: 1500, reference_strain: -0.0640, bundle: PCLpm}
    LCL:      {femur_m: [-0.02230, 0.03118], tibia_m: [-0.03402, -0.02420], stiffness_n: 2400, reference_strain: 0.0600, bundle: LCL}
    MCLant:   {femur_m: [-0.01897, 0.03871], tibia_m: [-0.01105, -0.03839], stiffness_n: 3000, reference_strain: 0.0388, bundle: MCLs}
    MCLdeep:  {femur_m: [-0.02013, 0.02825], tibia_m: [-0.01858, -0.00580], stiffness_n: 2500, reference_strain: 0.0160, bundle: MCLd}
    MCLoblq:  {femur_m: [-0.027864, 0.024268], tibia_m: [-0.03623, -0.00956], stiffness_n: 2500, reference_strain: 0.0298, bundle: MCLp}
    PSCAPmed: {femur_m: [-0.03076, 0.04341], tibia_m: [-0.03988, -0.00728], stiffness_n: 2000, reference_strain: -0.0233, bundle: pCAP}
    PSCAPlat: {femur_m: [-0.03095, 0.04309], tibia_m: [-0.03900, -0.00856], stiffness_n: 2000, reference_strain: -0.0265, bundle: pCAP}

viscoelastic:
  # Strain-rate factor alpha(r) = C0 + C1 r + C2 r^2 + C3 r^3 (thesis Eq. 41), fitted with the
  # thesis's regression (Eqs. 40-41: factors of each loading curve against the 0.01 1/s one,
  # least-squares cubic over 12 evenly spaced rates, residual RMS 0.047, largest error 0.11
  # at 0.1 1/s) by `kneesim fit-viscoelastic acl_rate_curves_wide.csv`. The curves are
  # generated by kneesim.parameters.generate_rate_curves (--rate-max 1.5 --n-rates 12
  # --spacing linear) from the human-ACL exponential hyperelastic model with a two-term
  # Prony series of the Ansys Mechanical APDL Technology Showcase, Example 32 (2024 R2;
  # elastic constants attributed there to Pena et al.), in Fung's quasi-linear viscoelastic
  # reduction. Range [0.01, 1.5] 1/s: it covers the 99th percentile of the loading rates
  # (1.42 1/s, ACL 5 %) of the nervous-leg test at 5-40 Hz on this knee; shortening fibres
  # (r < 0.01 1/s) get alpha(0.01), as every factor fitted on loading curves, and rates above
  # 1.5 1/s alpha(1.5) (docs/strain-rate.md). `make viscoelastic-coefficients` regenerates
  # both. Applied to every fibre (the thesis used fibre-specific data; only ACL data with
  # constants were available).
  coefficients: [1.0589936260168586, 1.9857499761654136, -2.2334985529759828, 0.7834100045180107]
  strain_rate_min_per_s: 0.01
  strain_rate_max_per_s: 1.5
  source: "acl_rate_curves_wide.csv (Ansys MAPDL Technology Showcase Ex. 32 human ACL, QLV loading ramps 0.01-1.5 1/s), Eqs. 40-41 fit"

contact:
  tibiofemoral:
    # F = k A (thesis section 3.5 / 4.8). CALIBRATED against targets C2-C4: the low end of
    # the 0.6e8-4e8 N/m^2 range derived from the lenhart2015 cartilage (E = 5 MPa, nu = 0.45,
    # h = 3-6 mm, width 20-60 mm), which puts the femur mode lowest (68 Hz with ACL 5 %,
    # linearised, still above the band of C2-C3); see docs/calibration.md.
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
  # Base (quadriceps tendon attachment): ESTIMATE, the plate's proximal pole, CoM + h/2 =
  # 20 mm in y, at the anterior half (x = 28 mm). Apex (patellar tendon origin): the mean
  # patellar end point of the lenhart2015 PT1-PT6 strands, on the plate's distal-anterior
  # face, so the tendon's insertions and slack length come from one source.
  base_m: [0.028, 0.053]
  apex_m: [0.03588, 0.01961]

patellar_tendon:
  # One fibre from the patellar apex to the tibial tuberosity (thesis 4.5.9), fibre law of
  # Eqs. 35-37 with eps0 = ligaments.transition_strain_eps0, mapped from the lenhart2015
  # PT1-PT6 strands like the ligaments: tuberosity = mean tibial end point; stiffness = 6 x
  # 3000 N/strain = 18000 N/strain (k_l = k / L0 = 389 N/mm; Orozco et al. 2018, Table 1:
  # 545 N/mm); slack length = 2D length / (1 + mean strand strain 0.0115).
  # The patellar end is the patella's `apex_m` landmark (the PT strands' mean there).
  stiffness_n: 18000
  slack_length_m: 0.04630
  tibia_m: [0.01376, -0.02167]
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
  force_table: quadriceps_force_lenhart2015.csv
