import usdlight.usd_validation

usdlight.usd_validation.register_plugin_validators()
