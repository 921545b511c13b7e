"""Rule scene_truth (paper 3.1, Fig 8): the optical image in the preprocessed SAR geometry
through the truth DSM, the pair's correlation and mutual information (the scene part of the
summary) and Fig 8 (:func:`saropt.scene.truth_files.scene_truth_files`)."""


def main(snakemake):
    from numba import set_num_threads

    from saropt.scene.truth_files import scene_truth_files

    set_num_threads(max(int(snakemake.threads), 1))
    scene_truth_files(dict(snakemake.input), dict(snakemake.output),
                      area=dict(snakemake.params.area))


if "snakemake" in globals():
    from saropt.io.logs import run_rule

    run_rule(main, snakemake)  # noqa: F821
