"""Rule generate_scene (paper 3.1, Table 1, Fig 7): a synthetic study area, rendered through
the rigorous SAR and pushbroom models and written as the products a user would bring, with
the truth (:func:`saropt.scene.files.generate_scene_files`)."""


def main(snakemake):
    from numba import set_num_threads

    from saropt.scene.files import generate_scene_files

    set_num_threads(max(int(snakemake.params.cfg["render_threads"] or snakemake.threads), 1))
    generate_scene_files(dict(snakemake.params.area), dict(snakemake.output),
                         pixel_spacing_m=float(snakemake.params.preprocess["pixel_spacing_m"]))


if "snakemake" in globals():
    from saropt.io.logs import run_rule

    run_rule(main, snakemake)  # noqa: F821
