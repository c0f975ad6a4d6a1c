"""The user's files: muscle parameter files and the named sets (`parameter_file`), result
folders that bad input or an interruption cannot damage (`output_folder`)."""
