"""Names of the knee model's ligaments and fibres (thesis Table 4, sections 2.3 and 4.6).

Plain data at the bottom of the package: the scenario schema checks deficiency names against
it, the model orders its fibres by it, result files label their fibre axes with it.
"""

#: Fibre order of the thesis's Table 4.
FIBRE_NAMES = (
    "ACLant", "ACLpos", "PCLant", "PCLpos", "LCL",
    "MCLant", "MCLdeep", "MCLoblq", "PSCAPmed", "PSCAPlat",
)  # fmt: skip

#: Ligaments and the fibres that model them (thesis sections 2.3, 4.6).
LIGAMENT_FIBRES = {
    "ACL": ("ACLant", "ACLpos"),
    "PCL": ("PCLant", "PCLpos"),
    "MCL": ("MCLant", "MCLdeep", "MCLoblq"),
    "LCL": ("LCL",),
    "PSCAP": ("PSCAPmed", "PSCAPlat"),
}
