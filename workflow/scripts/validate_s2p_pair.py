"""Rule validate_s2p_pair (target ``validation``): RPC stereo on s2p's real Pleiades pair
against s2p's DSM, read in place (:func:`saropt.stereo.pair_files.validate_s2p_pair_files`;
``"status": "data_absent"`` when the data is not there)."""


def main(snakemake) -> None:
    from saropt.stereo.pair_files import validate_s2p_pair_files

    validate_s2p_pair_files(snakemake.params.data_dir,
                            {"comparison": snakemake.output.comparison},
                            matching_cfg=dict(snakemake.params.matching),
                            validation_cfg=dict(snakemake.params.cfg))


if "snakemake" in globals():
    from saropt.io.logs import run_rule

    run_rule(main, snakemake)  # noqa: F821
