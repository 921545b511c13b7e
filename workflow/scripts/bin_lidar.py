"""Rule bin_lidar (paper 3.5): an area's LiDAR binned once into ground blocks for all its
costs' evaluations (:func:`saropt.evaluation.files.bin_lidar_files`)."""


def main(snakemake):
    from saropt.evaluation.files import bin_lidar_files

    bin_lidar_files({"lidar": snakemake.input.lidar}, {"blocks": snakemake.output.blocks},
                    cfg=snakemake.params.cfg, area=snakemake.params.area)


if "snakemake" in globals():
    from saropt.io.logs import run_rule

    run_rule(main, snakemake)  # noqa: F821
