"""Rules validate_s2p_case and s2p_case_absent (target ``validation``): RPC stereo on one
of s2p's real Pleiades cases against s2p's DSM, read in place
(:func:`saropt.stereo.case_files.validate_s2p_case_files`), or, when the case is not in
the data folder, its ``"status": "data_absent"`` (:func:`saropt.stereo.case_files.write_case_absent`)."""


def main(snakemake) -> None:
    from saropt.stereo.case_files import case_present, validate_s2p_case_files, write_case_absent

    data_dir, case = snakemake.params.data_dir, snakemake.wildcards.case
    if not case_present(data_dir, case):
        write_case_absent(data_dir, case, snakemake.output.comparison)
        return
    validate_s2p_case_files(data_dir, case, dict(snakemake.output.items()),
                            matching_cfg=dict(snakemake.params.matching),
                            validation_cfg=dict(snakemake.params.cfg))


if "snakemake" in globals():
    from saropt.io.logs import run_rule

    run_rule(main, snakemake)  # noqa: F821
