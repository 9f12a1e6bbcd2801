# Uncertainty of the "lenhart2015" parameter set: how the values vary between people.
# Each entry moves the named values of lenhart2015_knee.yaml (dotted keys); the nominal
# values stay there. apply: scale -> value = nominal x draw; offset -> value = nominal + draw.
# Units: "1" = dimensionless (a factor, or a strain offset). Every spread names its source;
# ESTIMATE marks an engineering judgement, with its reason (the project's references give
# no population table for these values).
parameter_set: lenhart2015
description: >-
  Between-person spread of ligament stiffness, ligament slack (reference strain), cartilage
  stiffness, body mass and height for the default knee.
parameters:
  # Ligament stiffness: a factor per ligament, shared by its fibres (bundles of one
  # ligament vary together: ESTIMATE). Spread: the coefficient of variation of the human
  # MCL tangent modulus along the fibres, 332.2 +- 58.3 MPa = 17.5 % (Quapp and Weiss 1998,
  # J Biomech Eng 120:757, abstract), taken as sigma of ln(k) for every ligament (ESTIMATE:
  # the only measured between-specimen spread of a knee ligament's stiffness at hand).
  acl_stiffness:
    keys: [ligaments.fibres.ACLant.stiffness_n, ligaments.fibres.ACLpos.stiffness_n]
    apply: scale
    units: "1"
    distribution: {kind: lognormal, median: 1.0, sigma_log: 0.175}
    source: "Quapp and Weiss 1998 J Biomech Eng 120:757 (MCL modulus CV 17.5 %); ESTIMATE for the ACL"
  pcl_stiffness:
    keys: [ligaments.fibres.PCLant.stiffness_n, ligaments.fibres.PCLpos.stiffness_n]
    apply: scale
    units: "1"
    distribution: {kind: lognormal, median: 1.0, sigma_log: 0.175}
    source: "Quapp and Weiss 1998 J Biomech Eng 120:757 (MCL modulus CV 17.5 %); ESTIMATE for the PCL"
  mcl_stiffness:
    keys: [ligaments.fibres.MCLant.stiffness_n, ligaments.fibres.MCLdeep.stiffness_n,
           ligaments.fibres.MCLoblq.stiffness_n]
    apply: scale
    units: "1"
    distribution: {kind: lognormal, median: 1.0, sigma_log: 0.175}
    source: "Quapp and Weiss 1998 J Biomech Eng 120:757, abstract: MCL tangent modulus 332.2 +- 58.3 MPa (CV 17.5 %)"
  lcl_stiffness:
    keys: [ligaments.fibres.LCL.stiffness_n]
    apply: scale
    units: "1"
    distribution: {kind: lognormal, median: 1.0, sigma_log: 0.175}
    source: "Quapp and Weiss 1998 J Biomech Eng 120:757 (MCL modulus CV 17.5 %); ESTIMATE for the LCL"
  capsule_stiffness:
    keys: [ligaments.fibres.PSCAPmed.stiffness_n, ligaments.fibres.PSCAPlat.stiffness_n]
    apply: scale
    units: "1"
    distribution: {kind: lognormal, median: 1.0, sigma_log: 0.175}
    source: "Quapp and Weiss 1998 J Biomech Eng 120:757 (MCL modulus CV 17.5 %); ESTIMATE for the capsule"
  # Ligament slack: an offset of the reference strain (strain at full extension), shared
  # by the fibres of a ligament. ESTIMATE: standard deviation 0.015 truncated at +-0.03,
  # i.e. the +-0.03 allowance within which the default set's reference strains were
  # calibrated (docs/calibration.md) taken as two standard deviations. Published sets differ
  # by far more (Blankevoort 1991 / Marra 2015 aACL 0.06 in the AnyBody AMMR
  # Ligament_Properties.any against a mean lenhart2015 ACLam strand strain of -0.11).
  acl_reference_strain:
    keys: [ligaments.fibres.ACLant.reference_strain, ligaments.fibres.ACLpos.reference_strain]
    apply: offset
    units: "1"
    distribution: {kind: normal, mean: 0.0, sd: 0.015, truncate: [-0.03, 0.03]}
    source: "ESTIMATE: the +-0.03 calibration allowance of the default set as +-2 sd"
  pcl_reference_strain:
    keys: [ligaments.fibres.PCLant.reference_strain, ligaments.fibres.PCLpos.reference_strain]
    apply: offset
    units: "1"
    distribution: {kind: normal, mean: 0.0, sd: 0.015, truncate: [-0.03, 0.03]}
    source: "ESTIMATE: the +-0.03 calibration allowance of the default set as +-2 sd"
  mcl_reference_strain:
    keys: [ligaments.fibres.MCLant.reference_strain, ligaments.fibres.MCLdeep.reference_strain,
           ligaments.fibres.MCLoblq.reference_strain]
    apply: offset
    units: "1"
    distribution: {kind: normal, mean: 0.0, sd: 0.015, truncate: [-0.03, 0.03]}
    source: "ESTIMATE: the +-0.03 calibration allowance of the default set as +-2 sd"
  # Cartilage stiffness k of F = k A, tibio-femoral and patello-femoral together. The
  # elastic-foundation estimate from the lenhart2015 cartilage (E = 5 MPa, nu = 0.45,
  # h = 3 mm, contact width 20-60 mm) spans 1.3e8-3.8e8 N/m^2, a factor of 3 (the range of
  # the default set's calibration note). ESTIMATE: that factor of 3 as the central 90 % of
  # a lognormal about the calibrated value, sigma_log = ln(3) / (2 x 1.645) = 0.334,
  # truncated to [1/3, 3].
  cartilage_stiffness:
    keys: [contact.tibiofemoral.stiffness_n_per_m2, contact.patellofemoral.stiffness_n_per_m2]
    apply: scale
    units: "1"
    distribution: {kind: lognormal, median: 1.0, sigma_log: 0.334, truncate: [0.3333, 3.0]}
    source: "ESTIMATE from the elastic-foundation range 1.3e8-3.8e8 N/m^2 (lenhart2015 cartilage E 5 MPa, nu 0.45, h 3 mm, width 20-60 mm)"
  # Body size: segment masses and lengths scale with them (Winter's fractions).
  # ESTIMATE: a typical spread of adult body mass, coefficient of variation 15 %, truncated
  # at +-40 %; of adult height, standard deviation 0.07 m truncated at +-0.15 m.
  body_mass:
    keys: [body.mass_kg]
    apply: scale
    units: "1"
    distribution: {kind: normal, mean: 1.0, sd: 0.15, truncate: [0.6, 1.4]}
    source: "ESTIMATE: adult body-mass coefficient of variation 15 %"
  body_height:
    keys: [body.height_m]
    apply: offset
    units: "m"
    distribution: {kind: normal, mean: 0.0, sd: 0.07, truncate: [-0.15, 0.15]}
    source: "ESTIMATE: adult height standard deviation 0.07 m"
