# 3:7: tag '!!python/object/apply:os.system' is not allowed
name: evil
tree: !!python/object/apply:os.system ["echo pwned"]
